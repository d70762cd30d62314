"""Reading run logs back into the package's objects: channels, metadata, runs, coefficients, the whole study.

Logs are read record by record with the MCAP stream reader and CRC validation, so a truncated or
corrupted file yields everything before the damage plus a message saying where reading stopped.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from enum import StrEnum
from pathlib import Path

import numpy as np
import orjson
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from dlcc.capacity import ExactCapacity, Verification
from dlcc.case import Case, SimulationSpec, parse_case
from dlcc.coefficients import Binding, LoadCoefficients
from dlcc.controllers import module_of
from dlcc.controllers.law import FEEDBACK_LINEARIZATION
from dlcc.errors import DlccError
from dlcc.integrator import METHOD_LABELS
from dlcc.problem import Problem, build_problem
from dlcc.simulation import RunStatus, SimulationResult, TorqueSource, integration_method
from dlcc.study import StudyResult, StudyStatus
from fem_model.arm import ArmModel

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
        raise DlccError(f"log file {str(path)!r} " + ("is a folder, not a log" if path.is_dir() else
                                                     "is not a file" if path.exists() else "does not exist"))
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
            why = f"{type(err).__name__}: {err}" if str(err) else type(err).__name__  # EndOfFile has no text
            error = (f"the log {str(path)!r} is damaged or truncated: read {count} messages "
                     f"(last at log time {last_ns / 1e9:.4g} s) before the damage ({why})")
    return LogContents(path, channels, metadata, attachments, error)


# ---------------------------------------------------------------------------- back to objects
def _arr(msgs: list[dict], key: str) -> np.ndarray:
    return np.array([m[key] for m in msgs], dtype=float)


def xy_of(msgs: list[dict], key: str) -> np.ndarray:
    """The planar vectors ``m[key]`` ({"x", "y"}) of messages ``msgs``, shape (len(msgs), 2)."""
    return np.array([[m[key]["x"], m[key]["y"]] for m in msgs], dtype=float)


def problem_from_log(log: LogContents) -> Problem:
    """Rebuild the (simulation-free) problem from the case embedded in the log."""
    case_meta = log.metadata.get("case")
    if not case_meta:
        raise DlccError(f"the log {str(log.path)!r} has no embedded case: {log.error or 'not a dlcc log'}")
    import tomllib

    try:
        data = tomllib.loads(case_meta["toml"])
    except (tomllib.TOMLDecodeError, TypeError) as err:
        raise DlccError(f"the case embedded in the log {str(log.path)!r} is not valid TOML: {err}") from None
    case = parse_case(data, f"embedded in {log.path}")
    settings = log.metadata.get("settings", {})
    n_el = settings.get("n_elements_override")
    cutoff = settings.get("component_cutoff_hz_override")  # absent in logs written before the reduction existed
    problem = build_problem(case, case_meta["toml"], n_elements=int(n_el) if n_el not in (None, "", "None") else None,
                            component_cutoff_hz=float(cutoff) if cutoff not in (None, "", "None") else None)
    # the integration settings shape no part of the problem but its case: set them on the model they resolve with
    return replace(problem, case=case.model_copy(update={"simulation": logged_integration(case, settings,
                                                                                           problem.arm)}))


def logged_integration(case: Case, settings: dict, arm: ArmModel | None = None) -> SimulationSpec:
    """``case``'s integration settings with the method and tolerances the log says its runs used.

    Every log written before ``method`` was recorded ran DOPRI5 (the one integrator of that time), analytic and
    MuJoCo logs alike (a MuJoCo log's ``integrator`` names MuJoCo's, its analytic torque source ran DOPRI5). A log
    whose ``"auto"`` resolved to another method than it does today (the paper's law ran DOP853 before it ran
    exprb43; the table of ``fe_feedforward_pd`` too, which a log records as ``paper_law_method`` since) names the
    method it ran. So a replay resimulates what ran, not today's default. One method names both the loop and the
    paper's-law table, so a log of ``fe_feedforward_pd`` whose loop ran DOP853 (before 2026-12-24) but whose table
    ran as today's keeps ``"auto"``: its runs on the controller's own model are the table's run
    (:func:`dlcc.controllers.own_model_run`) and replay exactly, and only a run whose plant is not that model
    integrates its loop with exprb43 where it ran DOP853 (within the integrators' errors). Tolerances are the
    logged ones, except where the log says the case left them to the method (``rtol_setting = "default"``) and the
    method is still ``"auto"``: then they stay unset, so that a run that fell back to DOP853 does so again. ``arm``:
    the model the log's runs integrated, on which ``"auto"`` is resolved (:func:`dlcc.simulation.integration_method`).
    """
    sim = case.simulation
    method = settings.get("method", "dopri5")
    update: dict = {"method": method} if method in METHOD_LABELS or method == "auto" else {}
    ran = settings.get("closed_loop_method") or next(
        (m for m, label in METHOD_LABELS.items() if label == settings.get("integrator")), None)
    auto = case.model_copy(update={"simulation": sim.model_copy(update={"method": "auto"})})
    if update.get("method") == "auto" and ran in METHOD_LABELS and ran != integration_method(auto, arm=arm):
        own_runs_are_the_table = getattr(module_of(case.control.type), "own_model_run", None) is not None
        if not (own_runs_are_the_table and settings.get("paper_law_method") == integration_method(
                auto, law_kind=FEEDBACK_LINEARIZATION, arm=arm)):
            update["method"] = ran
    elif update.get("method") == "auto" and "paper_law_method" not in settings and case.control.type != "joint_pd":
        # before the paper's law ran exprb43, "auto" ran it with DOP853 everywhere, in the finite-element
        # feed-forward's table too (a log that records the paper's law's method is from after)
        update["method"] = "dop853"
    for key in ("rtol", "atol"):  # metadata values are strings
        if settings.get(f"{key}_setting") == "default" and update.get("method", sim.method) == "auto":
            update[key] = None
            continue
        try:
            value = float(settings.get(key, "nan"))
        except (TypeError, ValueError):
            continue
        if math.isfinite(value) and value > 0:
            update[key] = value
    return sim.model_copy(update=update) if update else sim


def result_from_log(log: LogContents, label: str, problem: Problem) -> SimulationResult:
    """Rebuild one run's SimulationResult from its logged signals (q̈ is not logged: zeros)."""
    src = log.runs()[label]
    get = lambda s: log.channels[f"/{src}/{label}/{s}"]  # noqa: E731
    joints, flex, ee, base = get("joints"), get("flexural"), get("end_effector"), get("base")
    k = min(len(joints.messages), len(flex.messages), len(ee.messages), len(base.messages))
    arm = problem.arm
    q = np.zeros((k, arm.n_q))
    qd = np.zeros((k, arm.n_q))
    q[:, :2] = xy_of(base.messages[:k], "position_m")
    qd[:, :2] = xy_of(base.messages[:k], "velocity_m_s")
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
        tip_m=xy_of(ee.messages[:k], "actual_m"), desired_tip_m=xy_of(ee.messages[:k], "desired_m"),
        base_force_n=xy_of(base.messages[:k], "force_n"), desired_theta_rad=desired_theta,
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
    inf = lambda v: np.inf if v is None else float(v)  # noqa: E731 - null: +∞, "-inf" (NEGATIVE_INFINITY_JSON): −∞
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


