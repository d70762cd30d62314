"""Reading run logs back: listing, figures from the log alone, resimulation, overlays, CSV and Parquet export.

Logs are read record by record with the MCAP stream reader and CRC validation,
so a truncated or corrupted file yields everything before the damage plus a
message saying where reading stopped.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

import numpy as np
import orjson
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from dlcc.capacity import Binding, ExactCapacity, LoadCoefficients, Verification
from dlcc.case import parse_case
from dlcc.errors import DlccError
from dlcc.problem import Problem, build_problem
from dlcc.simulation import RunStatus, SimulationResult, TorqueSource, simulate
from dlcc.study import StudyResult, StudyStatus

#: ``rerun(log, problem, payload_kg, run metadata) -> SimulationResult`` of one engine's logged run.
Resimulator = Callable[["LogContents", Problem, float, dict], SimulationResult]

_SIGNALS = ("joints", "flexural", "end_effector", "base")


@dataclass
class ChannelData:
    topic: str
    schema_name: str
    schema: dict
    log_time_ns: list[int] = field(default_factory=list)
    messages: list[dict] = field(default_factory=list)


@dataclass
class LogContents:
    """Everything read from one log.

    Attributes
    ----------
    channels : dict of topic to ChannelData
    metadata : dict of name to dict
    attachments : dict of name to bytes
    error : str or None
        Why reading stopped early (truncated or corrupted file), None when the file is intact.
    """

    path: Path
    channels: dict[str, ChannelData]
    metadata: dict[str, dict[str, str]]
    attachments: dict[str, bytes]
    error: str | None

    @property
    def status(self) -> str:
        return self.metadata.get("status", {}).get("status", "unfinished (no status record)")

    @property
    def summary(self) -> dict | None:
        text = self.metadata.get("status", {}).get("summary_json")
        return json.loads(text) if text else None

    def runs(self) -> dict[str, str]:
        """Run label → source, for every run whose four signal channels were read."""
        out = {}
        for topic in self.channels:
            parts = topic.strip("/").split("/")
            if len(parts) == 3 and parts[1] != "dlcc" and all(
                    f"/{parts[0]}/{parts[1]}/{s}" in self.channels for s in _SIGNALS):
                out[parts[1]] = parts[0]
        return out

    def duration_s(self) -> float:
        times = [c.log_time_ns[-1] for c in self.channels.values() if c.log_time_ns]
        return max(times) / 1e9 if times else 0.0


#: The first bytes of every MCAP file (MCAP specification, "Magic").
MCAP_MAGIC = b"\x89MCAP0\r\n"


def read_log(path: str | Path) -> LogContents:
    """Read a log as far as it is intact (CRCs validated)."""
    path = Path(path)
    if not path.is_file():
        raise DlccError(f"log file {str(path)!r} does not exist")
    with open(path, "rb") as f:
        head = f.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        raise DlccError(f"{str(path)!r} is not an MCAP log (it does not start with the MCAP magic bytes): give a "
                        "run.mcap, analytic.mcap or mujoco.mcap written by dlcc")
    schemas: dict[int, Schema] = {}
    chans: dict[int, ChannelData] = {}
    channels: dict[str, ChannelData] = {}
    metadata: dict[str, dict[str, str]] = {}
    attachments: dict[str, bytes] = {}
    error = None
    count = 0
    last_ns = 0
    with open(path, "rb") as f:
        try:
            for rec in StreamReader(f, validate_crcs=True).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    sch = schemas.get(rec.schema_id)
                    data = ChannelData(rec.topic, sch.name if sch else "",
                                       json.loads(sch.data) if sch and sch.data else {})
                    chans[rec.id] = data
                    channels.setdefault(rec.topic, data)
                elif isinstance(rec, Message):
                    ch = chans[rec.channel_id]
                    ch.log_time_ns.append(rec.log_time)
                    ch.messages.append(orjson.loads(rec.data))
                    count += 1
                    last_ns = rec.log_time
                elif isinstance(rec, Metadata):
                    metadata[rec.name] = dict(rec.metadata)
                elif isinstance(rec, Attachment):
                    attachments[rec.name] = bytes(rec.data)
        except Exception as err:  # any damage (McapError, EOF, CRC, zstd): keep what was read
            error = (f"the log {str(path)!r} is damaged or truncated: read {count} messages "
                     f"(last at log time {last_ns / 1e9:.4g} s) before {type(err).__name__}: {err}")
    return LogContents(path, channels, metadata, attachments, error)


# ---------------------------------------------------------------------------- back to objects
def _arr(msgs: list[dict], key: str) -> np.ndarray:
    return np.array([m[key] for m in msgs], dtype=float)


def _xy(msgs: list[dict], key: str) -> np.ndarray:
    return np.array([[m[key]["x"], m[key]["y"]] for m in msgs], dtype=float)


def problem_from_log(log: LogContents) -> Problem:
    """Rebuild the (simulation-free) problem from the case embedded in the log."""
    case_meta = log.metadata.get("case")
    if not case_meta:
        raise DlccError(f"the log {str(log.path)!r} has no embedded case: {log.error or 'not a dlcc log'}")
    import tomllib

    case = parse_case(tomllib.loads(case_meta["toml"]), f"embedded in {log.path}")
    settings = log.metadata.get("settings", {})
    n_el = settings.get("n_elements_override")
    cutoff = settings.get("component_cutoff_hz_override")  # absent in logs written before the reduction existed
    return build_problem(case, case_meta["toml"], n_elements=int(n_el) if n_el not in (None, "", "None") else None,
                         component_cutoff_hz=float(cutoff) if cutoff not in (None, "", "None") else None)


def result_from_log(log: LogContents, label: str, problem: Problem) -> SimulationResult:
    """Rebuild one run's SimulationResult from its logged signals (q̈ is not logged: zeros)."""
    src = log.runs()[label]
    get = lambda s: log.channels[f"/{src}/{label}/{s}"]  # noqa: E731
    joints, flex, ee, base = get("joints"), get("flexural"), get("end_effector"), get("base")
    k = min(len(joints.messages), len(flex.messages), len(ee.messages), len(base.messages))
    arm = problem.arm
    q = np.zeros((k, arm.n_q))
    qd = np.zeros((k, arm.n_q))
    q[:, :2] = _xy(base.messages[:k], "position_m")
    qd[:, :2] = _xy(base.messages[:k], "velocity_m_s")
    q[:, arm.theta_index] = _arr(joints.messages[:k], "theta_rad")
    qd[:, arm.theta_index] = _arr(joints.messages[:k], "theta_rate_rad_s")
    q[:, arm.flexural_index] = _arr(flex.messages[:k], "q")
    qd[:, arm.flexural_index] = _arr(flex.messages[:k], "q_rate")
    meta = log.metadata.get(f"run/{label}", {})
    t_s = np.array(joints.log_time_ns[:k]) / 1e9
    if joints.messages and "theta_desired_rad" in joints.messages[0]:
        desired_theta = _arr(joints.messages[:k], "theta_desired_rad")
    else:  # a log written before θ_d was logged: the case's reference at the logged times
        ref = problem.joint_ref[:, 0]
        desired_theta = np.stack([np.interp(t_s, problem.t_s, ref[:, j]) for j in range(ref.shape[1])], axis=1)
    return SimulationResult(
        status=_member(RunStatus, meta.get("status"), RunStatus.UNKNOWN), message=meta.get("message", ""),
        payload_kg=float(meta.get("payload_kg", "nan")),
        controller_payload_kg=float(meta.get("controller_payload_kg", "nan")),
        t_s=t_s, q=q, qd=qd, qdd=np.zeros_like(q),
        torque_nm=_arr(joints.messages[:k], "torque_nm"),
        upper_bound_nm=_arr(joints.messages[:k], "torque_upper_nm"),
        lower_bound_nm=_arr(joints.messages[:k], "torque_lower_nm"),
        tip_m=_xy(ee.messages[:k], "actual_m"), desired_tip_m=_xy(ee.messages[:k], "desired_m"),
        base_force_n=_xy(base.messages[:k], "force_n"), desired_theta_rad=desired_theta,
        wall_time_s=float(meta.get("wall_time_s", "nan")), n_rhs=int(meta.get("n_rhs", "0")),
        control=_member(TorqueSource, meta.get("control"), TorqueSource.CLOSED_LOOP),
        engine=meta.get("engine", "analytic"))


def _member(kind: type[StrEnum], value: str | None, default: StrEnum) -> StrEnum:
    """``kind(value)``, or ``default`` for a value the log does not have or this version does not know."""
    try:
        return kind(value)
    except ValueError:
        return default


def coefficients_from_log(log: LogContents) -> LoadCoefficients | None:
    topic = next((t for t in log.channels if t.endswith("/dlcc/coefficients")), None)
    summary = log.summary
    if topic is None or summary is None or "load_coefficient" not in summary:
        return None  # no coefficients, or a summary of another kind (a validation)
    ch = log.channels[topic]
    inf = lambda v: np.inf if v is None else v  # noqa: E731
    acc = np.array([inf(m["accuracy"]) for m in ch.messages], dtype=float)
    tor = np.array([[inf(v) for v in m["torque"]] for m in ch.messages], dtype=float)
    comb = np.array([inf(m["combined"]) for m in ch.messages], dtype=float)
    return LoadCoefficients(
        t_s=np.array(ch.log_time_ns) / 1e9, accuracy=acc, torque=tor, torque_as_printed=tor, combined=comb,
        coefficient=float(summary["load_coefficient"]),
        coefficient_as_printed=float(summary["load_coefficient_eq16_as_printed"]),
        accuracy_denominator_m=float(summary["accuracy_denominator_m"]),
        accuracy_unbounded=bool(summary["accuracy_unbounded_by_method"]),
        binding=Binding.from_dict(summary["binding"]),
        initial_payload_kg=float(summary["initial_payload_kg"]))


# ---------------------------------------------------------------------------- commands
def describe(log: LogContents, formatters: Mapping[str, Callable[[dict], str]] | None = None) -> str:
    """Channels, message counts, duration, status and the recorded summary.

    ``formatters`` maps a key that only one kind of summary has to that summary's formatter (the MuJoCo
    cross-check's: :data:`mujoco_sim.replay.SUMMARY_FORMATTERS`); a study's summary is formatted by
    :func:`dlcc.report.summary_table`, any other is listed as JSON.
    """
    lines = [f"log {log.path}", f"status: {log.status}"]
    msg = log.metadata.get("status", {}).get("message")
    if msg:
        lines.append(f"message: {msg}")
    if log.error:
        lines.append(f"WARNING: {log.error}")
    lines.append(f"duration: {log.duration_s():.4g} s of simulated time")
    width = max((len(t) for t in log.channels), default=10)
    lines.append(f"{'channel':<{width}}  {'schema':<24}  messages")
    for topic, ch in log.channels.items():
        lines.append(f"{topic:<{width}}  {ch.schema_name:<24}  {len(ch.messages)}")
    for name in sorted(n for n in log.metadata if n.startswith("run/")):
        m = log.metadata[name]
        lines.append(f"{name}: payload {float(m['payload_kg']):.4g} kg, {m['status']}"
                     + (f" ({m['message']})" if m.get("message") else ""))
    if log.summary:
        from dlcc.report import summary_table

        lines.append("recorded summary:")
        formatter = next((f for key, f in (formatters or {}).items() if key in log.summary), None)
        if formatter is not None:
            lines.append(formatter(log.summary))
        elif "load_coefficient" in log.summary:  # a study's (dlcc run)
            lines.append(summary_table(log.summary))
        else:
            lines.append(json.dumps(log.summary, indent=2))
    return "\n".join(lines)


def study_from_log(log: LogContents) -> StudyResult:
    """The study a ``dlcc run`` log records: its runs and coefficients, and from the recorded summary its
    status, verifications, exact search and timings (:meth:`Verification.from_dict`,
    :meth:`ExactCapacity.from_dict`). A truncated log gives what it holds: status ``unknown`` and no
    verification or search when the summary is missing.

    Raises
    ------
    DlccError
        If the log holds no complete run.
    """
    problem = problem_from_log(log)
    runs = {label: result_from_log(log, label, problem) for label in log.runs()}
    if not runs:
        raise DlccError(f"the log {str(log.path)!r} holds no complete run "
                        f"({log.error or 'status ' + log.status})")
    summary = log.summary if log.summary and "load_coefficient" in log.summary else {}
    status = _member(StudyStatus, summary.get("status"), StudyStatus.UNKNOWN)
    return StudyResult(status, problem, runs, coefficients_from_log(log),
                       Verification.from_dict(summary.get("verification")),
                       Verification.from_dict(summary.get("verification_additional")),
                       ExactCapacity.from_dict(summary.get("exact")),
                       {k: float(v) for k, v in summary.get("timing_s", {}).items()})


def replot(log: LogContents, out_dir: Path) -> list[Path]:
    """Regenerate the study figures from the log (no simulation)."""
    from dlcc.plots import plot_study

    return plot_study(study_from_log(log), out_dir)


def resimulate(log: LogContents, resimulators: Mapping[str, Resimulator] | None = None
               ) -> dict[str, dict[str, float]]:
    """Re-run every logged run from the embedded case; largest |logged − new| per signal.

    Analytic runs are re-run here; a run of another engine by ``resimulators[engine]``
    (``mujoco_sim.replay.RESIMULATORS`` for MuJoCo, or use :func:`mujoco_sim.replay.resimulate`).
    """
    problem = problem_from_log(log)
    out: dict[str, dict[str, float]] = {}
    for label, src in log.runs().items():
        logged = result_from_log(log, label, problem)
        meta = log.metadata.get(f"run/{label}", {})
        ctrl = float(meta.get("controller_payload_kg", logged.payload_kg))
        if src != "analytic":
            rerun = (resimulators or {}).get(src)
            if rerun is None:
                raise DlccError(f"the log's run {label!r} ran on {src!r}: re-running it needs that engine's "
                                "resimulator (mujoco_sim.replay.resimulate for MuJoCo)")
            fresh = rerun(log, problem, logged.payload_kg, meta)
        else:
            fresh = simulate(problem, logged.payload_kg, controller_payload_kg=ctrl)
        # the log may keep every k-th output sample: compare at the logged times
        idx = np.searchsorted(fresh.t_s, logged.t_s - 0.5e-9)
        keep = (idx < len(fresh.t_s)) & (np.abs(fresh.t_s[np.minimum(idx, len(fresh.t_s) - 1)] - logged.t_s) < 1e-9)
        i, lg = idx[keep], np.nonzero(keep)[0]
        th, fl = problem.arm.theta_index, problem.arm.flexural_index
        out[label] = {
            "theta_rad": float(np.abs(fresh.q[i][:, th] - logged.q[lg][:, th]).max()),
            "flexural": float(np.abs(fresh.q[i][:, fl] - logged.q[lg][:, fl]).max()),
            "torque_nm": float(np.abs(fresh.torque_nm[i] - logged.torque_nm[lg]).max()),
            "tip_m": float(np.abs(fresh.tip_m[i] - logged.tip_m[lg]).max()),
            "base_force_n": float(np.abs(fresh.base_force_n[i] - logged.base_force_n[lg]).max()),
            "samples_compared": int(keep.sum()), "samples_logged": len(logged.t_s),
        }
    return out


def overlay(a: LogContents, b: LogContents, out_dir: Path) -> dict[str, dict[str, float]]:
    """Compare the deviation of every run the two logs share; writes deviation_overlay.png."""
    import matplotlib.pyplot as plt

    from dlcc.plots import save_figure

    common = sorted(set(a.runs()) & set(b.runs()))
    if not common:
        raise DlccError(f"the logs share no run: {sorted(a.runs())} vs {sorted(b.runs())}")
    stats: dict[str, dict[str, float]] = {}
    out_dir.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(common), 1, figsize=(7, 2.6 * len(common)), squeeze=False)
    for ax, label in zip(axes[:, 0], common, strict=True):
        series = []
        for log in (a, b):
            ch = log.channels[f"/{log.runs()[label]}/{label}/end_effector"]
            series.append((np.array(ch.log_time_ns) / 1e9, _xy(ch.messages, "deviation_m")))
        (ta, da), (tb, db) = series
        db_on_a = np.stack([np.interp(ta, tb, db[:, j]) for j in range(2)], axis=1)
        inside = ta <= tb[-1]
        diff = np.hypot(*(da[inside] - db_on_a[inside]).T)
        peak_a = float(np.hypot(*da.T).max())
        stats[label] = {"peak_deviation_a_m": peak_a, "peak_deviation_b_m": float(np.hypot(*db.T).max()),
                        "max_difference_m": float(diff.max()),
                        "rms_difference_m": float(np.sqrt(np.mean(diff**2))),
                        "deviation_nrmse": float(np.sqrt(np.mean(diff**2)) / peak_a) if peak_a > 0 else 0.0}
        ax.plot(ta, np.hypot(*da.T) * 1e3, label=f"A: {a.runs()[label]}, {a.path}", lw=1)
        ax.plot(tb, np.hypot(*db.T) * 1e3, "--", label=f"B: {b.runs()[label]}, {b.path}", lw=1)
        ax.set_ylabel(f"{label}\n|deviation| [mm]")
        ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    save_figure(fig, out_dir / "deviation_overlay.png")
    return stats


def _flatten(prefix: str, value, row: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else k, v, row)
    elif isinstance(value, list):
        if value and isinstance(value[0], dict):  # scene primitives: not tabular
            row[prefix] = json.dumps(value)
        else:
            for i, v in enumerate(value):
                _flatten(f"{prefix}[{i}]", v, row)
    else:
        row[prefix] = value


def scene_channels(log: LogContents) -> list[str]:
    """Topics of the ``foxglove.SceneUpdate`` channels: 3-D line strips for Foxglove, which :func:`export_csv` skips."""
    return [t for t, ch in log.channels.items() if ch.schema_name == "foxglove.SceneUpdate"]


def channel_table(ch: ChannelData) -> tuple[list[str], list[dict]]:
    """One channel as a table: the column names (``log_time_s``, then the flattened message fields) and its rows.

    Nested objects become dotted names (``deviation_m.x``), arrays indexed ones (``theta_rad[0]``); ``null``
    (an unbounded load coefficient) is ``None``.
    """
    rows = []
    for t, m in zip(ch.log_time_ns, ch.messages, strict=True):
        row = {"log_time_s": t / 1e9}
        _flatten("", m, row)
        rows.append(row)
    return (list(rows[0]) if rows else ["log_time_s"]), rows


def _exported_channels(log: LogContents, out_dir: Path, suffix: str):
    """(topic, channel, file path) of every channel written as a table (all but :func:`scene_channels`)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    skip = set(scene_channels(log))
    for topic, ch in log.channels.items():
        if topic not in skip:
            yield topic, ch, out_dir / (topic.strip("/").replace("/", "__") + suffix)


def export_csv(log: LogContents, out_dir: Path) -> list[Path]:
    """One CSV per channel (:func:`channel_table`).

    The ``foxglove.SceneUpdate`` channels (:func:`scene_channels`) are not tables and are skipped:
    the link shapes they draw are the ``flexural`` channel's coordinates, which are exported.
    """
    files = []
    for _, ch, path in _exported_channels(log, out_dir, ".csv"):
        columns, rows = channel_table(ch)
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=columns)
            w.writeheader()
            w.writerows(rows)
        files.append(path)
    return files


def export_parquet(log: LogContents, out_dir: Path) -> list[Path]:
    """One Parquet file per channel, the same tables as :func:`export_csv` with typed columns.

    For pandas (``pd.read_parquet``) and polars (``pl.read_parquet``); needs ``pyarrow``
    (``pip install 'dlcc[parquet]'``). Numbers are float64 (``null`` → missing), the log time too.
    """
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise DlccError("Parquet export needs pyarrow: pip install 'dlcc[parquet]' (or pip install pyarrow)") from None
    files = []
    for topic, ch, path in _exported_channels(log, out_dir, ".parquet"):
        columns, rows = channel_table(ch)
        arrays = {c: [r.get(c) for r in rows] for c in columns}
        table = pa.table({c: pa.array(v, type=_arrow_type(pa, v)) for c, v in arrays.items()},
                         metadata={"topic": topic, "schema": ch.schema_name, "source_log": str(log.path)})
        pq.write_table(table, path)
        files.append(path)
    return files


def _arrow_type(pa, values: list):
    """float64 for numbers (ints too, so that a column never changes type between logs), else inferred."""
    present = [v for v in values if v is not None]
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.float64()
    return None
