"""Run logs in MCAP: JSON messages with a JSON Schema per channel, readable by standard MCAP tools.

One log holds every run of a study under ``/<source>/<run>/<signal>`` (source
``analytic``; ``mujoco`` for the cross-check), log time = simulation time in
nanoseconds:

* ``joints``: θ and the desired θ_d [rad], θ̇ [rad/s], commanded τ [N·m], bounds U± [N·m]
* ``flexural``: the flexural coordinates and their rates, tip deflection [m] and slope [rad] of each link
* ``end_effector``: desired, actual, deviation [m] and its magnitude
* ``base``: position [m], velocity [m/s], force [N]
* ``links``: the deformed links as a ``foxglove.SceneUpdate`` of line strips in frame ``world`` (at most 50 Hz)
* ``base_frame``: a ``foxglove.FrameTransform`` from ``world`` to the moving base, frame
  ``<source>/<run>/base``, at the same instants (so Foxglove's 3D panel finds the ``world`` frame
  the drawings use, and can follow the base)
* ``/<source>/dlcc/coefficients``: C_p, C_a per joint and C along the path (null = unbounded, +∞; ``"-inf"``:
  −∞, :data:`dlcc.log.NEGATIVE_INFINITY_JSON`)

Metadata records hold the case file, versions, integrator settings, each run's
payload and status, the study's status and summary; the case TOML is also an
attachment. Messages are encoded (orjson) and written by a worker thread while the next
simulation runs (the compiled integrator releases the GIL), and a study that
fails part-way still closes the file with status ``failed`` and the message.
"""

from __future__ import annotations

import json
import platform
import queue
import sys
import threading
import time
from collections.abc import Callable
from enum import StrEnum
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import orjson
from mcap.writer import CompressionType, Writer

from dlcc.coefficients import LoadCoefficients
from dlcc.errors import DlccError, OutputError
from dlcc.log import NEGATIVE_INFINITY_JSON
from dlcc.parallel import was_interrupted
from dlcc.simulation import SimulationResult
from fem_model.arm import ArmModel
from fem_model.beam import deflection_along


class LogStatus(StrEnum):
    """Final status recorded in a run log's ``status`` metadata."""

    COMPLETED = "completed"
    FAILED = "failed"
    INTERRUPTED = "interrupted"


SCENE_PERIOD_S = 0.02
#: Default spacing of the logged samples [s] (see :class:`RunLog`).
LOG_STEP_S = 2e-3


def _vec(n: int) -> dict:
    return {"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n}


def _xy(desc: str) -> dict:
    return {"type": "object", "description": desc, "required": ["x", "y"], "additionalProperties": False,
            "properties": {"x": {"type": "number"}, "y": {"type": "number"}}}


def _obj(title: str, props: dict) -> dict:
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title, "type": "object",
            "required": list(props), "additionalProperties": False, "properties": props}


def schemas(n_joints: int, n_flex: int) -> dict[str, dict]:
    """JSON Schemas of every channel for an arm with ``n_joints`` joints and ``n_flex`` flexural dofs."""
    n = n_joints
    xyz = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
    time_schema = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
    line = {"type": "object", "properties": {
        "type": {"type": "integer"}, "pose": {"type": "object", "properties": {
            "position": xyz, "orientation": {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}}},
        "thickness": {"type": "number"}, "scale_invariant": {"type": "boolean"},
        "points": {"type": "array", "items": xyz},
        "color": {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}},
        "colors": {"type": "array"}, "indices": {"type": "array"}}}
    entity = {"type": "object", "properties": {
        "timestamp": time_schema, "frame_id": {"type": "string"}, "id": {"type": "string"},
        "lifetime": time_schema, "frame_locked": {"type": "boolean"}, "metadata": {"type": "array"},
        "arrows": {"type": "array"}, "cubes": {"type": "array"}, "spheres": {"type": "array"},
        "cylinders": {"type": "array"}, "lines": {"type": "array", "items": line},
        "triangles": {"type": "array"}, "texts": {"type": "array"}, "models": {"type": "array"}}}
    nullable = {"type": ["number", "null"]}
    coefficient = {"anyOf": [nullable, {"const": NEGATIVE_INFINITY_JSON}]}  # null: +∞, "-inf": −∞
    return {
        "dlcc.JointState": _obj("dlcc.JointState", {
            "theta_rad": _vec(n), "theta_desired_rad": _vec(n), "theta_rate_rad_s": _vec(n), "torque_nm": _vec(n),
            "torque_upper_nm": _vec(n), "torque_lower_nm": _vec(n)}),
        "dlcc.Flexural": _obj("dlcc.Flexural", {
            "q": _vec(n_flex), "q_rate": _vec(n_flex), "tip_deflection_m": _vec(n), "tip_slope_rad": _vec(n)}),
        "dlcc.EndEffector": _obj("dlcc.EndEffector", {
            "desired_m": _xy("desired tip position"), "actual_m": _xy("actual tip position"),
            "deviation_m": _xy("actual minus desired"), "deviation_norm_m": {"type": "number", "minimum": 0}}),
        "dlcc.Base": _obj("dlcc.Base", {
            "position_m": _xy("base position"), "velocity_m_s": _xy("base velocity"),
            "force_n": _xy("force the base applies to follow its path")}),
        "dlcc.LoadCoefficients": _obj("dlcc.LoadCoefficients", {
            "accuracy": coefficient, "torque": {"type": "array", "items": coefficient, "minItems": n, "maxItems": n},
            "combined": coefficient}),
        "foxglove.FrameTransform": {
            "$schema": "https://json-schema.org/draft/2020-12/schema", "title": "foxglove.FrameTransform",
            "type": "object", "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"],
            "properties": {"timestamp": time_schema, "parent_frame_id": {"type": "string"},
                           "child_frame_id": {"type": "string"}, "translation": xyz,
                           "rotation": {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}}},
        "foxglove.SceneUpdate": {"$schema": "https://json-schema.org/draft/2020-12/schema",
                                 "title": "foxglove.SceneUpdate", "type": "object",
                                 "properties": {"deletions": {"type": "array"},
                                                "entities": {"type": "array", "items": entity}}},
    }


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for pkg in ("dlcc", "numpy", "scipy", "numba", "pydantic", "mcap", "matplotlib"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _json_rows(a: np.ndarray) -> list[bytes]:
    """JSON text of every row of a 2-D float array, without the brackets, in one C call (orjson).

    Non-finite values become ``null`` (orjson's rule), which the schemas allow where they occur.
    """
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.shape[0] == 0:
        return []
    if a.shape[1] == 0:
        return [b""] * a.shape[0]
    return orjson.dumps(a, option=orjson.OPT_SERIALIZE_NUMPY)[2:-2].split(b"],[")


def _json_values(a: np.ndarray) -> list[bytes]:
    """JSON text of every element of a 1-D float array."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    return orjson.dumps(a, option=orjson.OPT_SERIALIZE_NUMPY)[1:-1].split(b",") if len(a) else []


_NEGATIVE_INFINITY = orjson.dumps(NEGATIVE_INFINITY_JSON)


def _coefficient_values(a: np.ndarray) -> list[bytes]:
    """:func:`_json_values` of load coefficients: +∞ as ``null``, −∞ as ``"-inf"`` (orjson writes both as null)."""
    out = _json_values(a)
    for i in np.flatnonzero(np.isneginf(a)).tolist():
        out[i] = _NEGATIVE_INFINITY
    return out


def _coefficient_rows(a: np.ndarray) -> list[bytes]:
    """:func:`_json_rows` of load coefficients (:func:`_coefficient_values`' rule for ±∞)."""
    out = _json_rows(a)
    for i in np.flatnonzero(np.isneginf(a).any(axis=1)).tolist():
        out[i] = b",".join(_coefficient_values(a[i]))
    return out


def _every(t_s: np.ndarray, log_step_s: float) -> int:
    """Keep every k-th output sample so that samples are ``log_step_s`` apart (k ≥ 1)."""
    dt = t_s[1] - t_s[0] if len(t_s) > 1 else log_step_s
    return max(1, int(round(log_step_s / dt)))


# Message templates: each message is one bytes % (row, row, ...), the rows JSON-encoded per column in bulk.
# This is 5x cheaper than building a dict per message and encoding it (measured: 3 ms instead of 16 ms for
# 2000 joint-state messages); the schema test checks every message against its JSON Schema.
_JOINTS = (b'{"theta_rad":[%s],"theta_desired_rad":[%s],"theta_rate_rad_s":[%s],"torque_nm":[%s],'
           b'"torque_upper_nm":[%s],"torque_lower_nm":[%s]}')
_FLEX = b'{"q":[%s],"q_rate":[%s],"tip_deflection_m":[%s],"tip_slope_rad":[%s]}'
_XY = b'{"x":%s,"y":%s}'
_EE = (b'{"desired_m":{"x":%s,"y":%s},"actual_m":{"x":%s,"y":%s},"deviation_m":{"x":%s,"y":%s},'
       b'"deviation_norm_m":%s}')
_BASE = b'{"position_m":{"x":%s,"y":%s},"velocity_m_s":{"x":%s,"y":%s},"force_n":{"x":%s,"y":%s}}'


def run_messages(result: SimulationResult, arm: ArmModel, log_step_s: float = 0.0, base_frame: str = "base"
                 ) -> dict[str, tuple[str, list[tuple[int, bytes]]]]:
    """Encode one run: signal name → (schema name, [(log_time_ns, JSON bytes)]).

    ``log_step_s`` thins the output grid (0: every sample); ``base_frame`` names the base's frame in
    the ``base_frame`` channel's transforms.
    """
    result = _thin(result, _every(result.t_s, log_step_s))
    t_ns = np.round(result.t_s * 1e9).astype(np.int64).tolist()
    th = arm.theta_index
    flex = arm.flexural_index
    tip_d = [arm.link_flex_slice(i).stop - 2 for i in range(arm.n_links)]
    tip_s = [arm.link_flex_slice(i).stop - 1 for i in range(arm.n_links)]
    q, qd = result.q, result.qd
    rows, vals = _json_rows, _json_values

    def xy(a: np.ndarray) -> tuple[list[bytes], list[bytes]]:
        return vals(a[:, 0]), vals(a[:, 1])

    joints = [_JOINTS % c for c in zip(rows(q[:, th]), rows(result.desired_theta_rad), rows(qd[:, th]),
                                       rows(result.torque_nm),
                                       rows(result.upper_bound_nm), rows(result.lower_bound_nm))]
    flexural = [_FLEX % c for c in zip(rows(q[:, flex]), rows(qd[:, flex]), rows(q[:, tip_d]), rows(q[:, tip_s]))]
    ee = [_EE % c for c in zip(*xy(result.desired_tip_m), *xy(result.tip_m), *xy(result.deviation_m),
                               vals(result.deviation_norm_m))]
    base = [_BASE % c for c in zip(*xy(q[:, :2]), *xy(qd[:, :2]), *xy(result.base_force_n))]
    return {"joints": ("dlcc.JointState", list(zip(t_ns, joints))),
            "flexural": ("dlcc.Flexural", list(zip(t_ns, flexural))),
            "end_effector": ("dlcc.EndEffector", list(zip(t_ns, ee))), "base": ("dlcc.Base", list(zip(t_ns, base))),
            "links": ("foxglove.SceneUpdate", _scene(result, arm, t_ns)),
            "base_frame": ("foxglove.FrameTransform", _frames(result, t_ns, base_frame))}


def _thin(result: SimulationResult, every: int) -> SimulationResult:
    if every == 1:
        return result
    from dataclasses import fields, replace

    arrays = {f.name: getattr(result, f.name)[::every] for f in fields(result)
              if isinstance(getattr(result, f.name), np.ndarray)}
    return replace(result, **arrays)


def link_points_batch(arm: ArmModel, q: np.ndarray, x_fraction: np.ndarray) -> list[np.ndarray]:
    """:func:`fem_model.shapes.link_points` for many states at once: q (k, n_q) → per link (k, m, 2)."""
    origin = q[:, :2].copy()
    phi = np.zeros(len(q))
    out = []
    for i, spec in enumerate(arm.links):
        phi = phi + q[:, arm.theta_index[i]]
        delta = q[:, arm.link_flex_slice(i)]
        x = x_fraction * spec.length_m
        v = deflection_along(arm.nodal_flexural(i, delta), spec.length_m, spec.n_elements, x)  # (k, m)
        c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
        out.append(origin[:, None, :] + np.stack([c * x - s * v, s * x + c * v], axis=-1))
        tip_v = delta[:, -2:-1]
        origin = origin + np.concatenate([c * spec.length_m - s * tip_v, s * spec.length_m + c * tip_v], axis=1)
        phi = phi + delta[:, -1]
    return out


def _scene(result: SimulationResult, arm: ArmModel, t_ns: list[int]) -> list[tuple[int, bytes]]:
    """``foxglove.SceneUpdate`` of the deformed links (11 points each) every SCENE_PERIOD_S."""
    rows = _scene_rows(result, len(t_ns))
    if len(rows) == 0:
        return []
    links = link_points_batch(arm, result.q[rows], np.linspace(0.0, 1.0, 11))
    colors = [b'{"r":0.1,"g":0.4,"b":0.9,"a":1.0}', b'{"r":0.9,"g":0.4,"b":0.1,"a":1.0}']
    line = (b'{"type":0,"pose":{"position":{"x":0,"y":0,"z":0},"orientation":{"x":0,"y":0,"z":0,"w":1}},'
            b'"thickness":0.02,"scale_invariant":false,"points":[%s],"color":%s,"colors":[],"indices":[]}')
    point = b'{"x":%s,"y":%s,"z":0.0}'
    entity = (b'{"deletions":[],"entities":[{"timestamp":{"sec":%d,"nsec":%d},"frame_id":"world","id":"arm",'
              b'"lifetime":{"sec":0,"nsec":0},"frame_locked":false,"metadata":[],"arrows":[],"cubes":[],'
              b'"spheres":[],"cylinders":[],"lines":[%s],"triangles":[],"texts":[],"models":[]}]}')
    coords = [(_json_values(p[:, :, 0].ravel()), _json_values(p[:, :, 1].ravel()), p.shape[1]) for p in links]
    out = []
    for r, row in enumerate(rows):
        t = t_ns[row]
        lines = []
        for k, (xs, ys, m) in enumerate(coords):
            pts = b",".join(point % (xs[j], ys[j]) for j in range(r * m, (r + 1) * m))
            lines.append(line % (pts, colors[k % 2]))
        out.append((t, entity % (t // 1_000_000_000, t % 1_000_000_000, b",".join(lines))))
    return out


def _scene_rows(result: SimulationResult, n_samples: int) -> np.ndarray:
    """Output samples drawn in the scene: every SCENE_PERIOD_S."""
    dt = result.t_s[1] - result.t_s[0] if len(result.t_s) > 1 else SCENE_PERIOD_S
    return np.arange(0, n_samples, max(1, int(round(SCENE_PERIOD_S / dt))))


def _frames(result: SimulationResult, t_ns: list[int], child_frame: str) -> list[tuple[int, bytes]]:
    """``foxglove.FrameTransform`` world → base (translation = base position, no rotation) at the scene's instants."""
    rows = _scene_rows(result, len(t_ns))
    template = (b'{"timestamp":{"sec":%d,"nsec":%d},"parent_frame_id":"world","child_frame_id":%s,'
                b'"translation":{"x":%s,"y":%s,"z":0.0},"rotation":{"x":0.0,"y":0.0,"z":0.0,"w":1.0}}')
    child = orjson.dumps(child_frame)
    xs, ys = _json_values(result.q[rows, 0]), _json_values(result.q[rows, 1])
    return [(t_ns[r], template % (t_ns[r] // 1_000_000_000, t_ns[r] % 1_000_000_000, child, x, y))
            for r, x, y in zip(rows, xs, ys, strict=True)]


def coefficient_messages(c: LoadCoefficients, log_step_s: float = 0.0) -> list[tuple[int, bytes]]:
    """The load coefficients along the path, one message per logged sample (null = unbounded, +∞; ``"-inf"``: −∞)."""
    k = _every(c.t_s, log_step_s)
    t_ns = np.round(c.t_s[::k] * 1e9).astype(np.int64).tolist()
    vals = _coefficient_values
    msgs = [b'{"accuracy":%s,"torque":[%s],"combined":%s}' % m
            for m in zip(vals(c.accuracy[::k]), _coefficient_rows(c.torque[::k]), vals(c.combined[::k]))]
    return list(zip(t_ns, msgs))


class RunLog:
    """Writer of one study's MCAP log; use as a context manager.

    Parameters
    ----------
    path : Path
    source : str
        ``"analytic"`` or ``"mujoco"``: the first part of every topic.
    case_name, case_text : str
        The case as loaded (metadata and attachment).
    arm : ArmModel
        The arm as simulated (payload-free); sets the channel shapes.
    settings : dict
        Integrator and model settings recorded as metadata.
    log_step_s : float
        Spacing of the logged samples [s]; 0 logs every output sample (0.5 ms). The default 2 ms
        (Nyquist 250 Hz) resolves case 1's first three arm modes (9.9, 32, 190 Hz at 0.5 kg) and
        keeps the log's CPU cost under 10 % of a study (``benchmarks/bench_log.py``); the fourth,
        ~450–490 Hz, whose amplitude is micrometres, is aliased — log every sample when it matters.
    """

    def __init__(self, path: Path, source: str, case_name: str, case_text: str, arm: ArmModel,
                 settings: dict[str, str], log_step_s: float = LOG_STEP_S) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.source = source
        self.log_step_s = log_step_s
        self._arm = arm
        self._schemas = schemas(arm.n_links, len(arm.flexural_index))
        self._file = open(path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, compression=CompressionType.ZSTD, enable_data_crcs=True)
        self._writer.start(profile="", library=f"dlcc {versions()['dlcc']}")
        self._schema_ids: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._queue: queue.Queue = queue.Queue()
        self._error: BaseException | None = None
        # The simulation thread needs the GIL back briefly between compiled (nogil) calls; with
        # the default 5 ms switch interval it would wait behind the encoder each time.
        self._switch_interval = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch_interval, 1e-4))
        self._thread = threading.Thread(target=self._work, name="dlcc-runlog", daemon=True)
        self._thread.start()
        now = time.time_ns()
        self._do(lambda: self._writer.add_attachment(now, 0, f"{case_name}.toml", "application/toml",
                                                     case_text.encode()))
        self._do(lambda: self._writer.add_metadata("case", {"name": case_name, "toml": case_text}))
        self._do(lambda: self._writer.add_metadata("versions", versions()))
        settings = {**settings, "log_step_s": log_step_s}
        self._do(lambda: self._writer.add_metadata("settings", {k: str(v) for k, v in settings.items()}))
        self._closed = False

    # ------------------------------------------------------------------ worker
    def _do(self, job: Callable[[], None]) -> None:
        self._queue.put(job)

    def _work(self) -> None:
        while True:
            job = self._queue.get()
            if job is None:
                return
            if self._error is None:
                try:
                    job()
                except BaseException as err:  # reported by close()
                    self._error = err

    def _channel(self, topic: str, schema_name: str) -> int:
        if schema_name not in self._schema_ids:
            self._schema_ids[schema_name] = self._writer.register_schema(
                schema_name, "jsonschema", json.dumps(self._schemas[schema_name]).encode())
        if topic not in self._channels:
            self._channels[topic] = self._writer.register_channel(topic, "json", self._schema_ids[schema_name])
        return self._channels[topic]

    def _write(self, topic: str, schema_name: str, messages: list[tuple[int, bytes]]) -> None:
        cid = self._channel(topic, schema_name)
        add = self._writer.add_message
        for seq, (t, data) in enumerate(messages):
            add(cid, log_time=t, data=data, publish_time=t, sequence=seq)

    # ------------------------------------------------------------------ API
    def add_run(self, label: str, result: SimulationResult) -> None:
        """Queue one simulation for writing (returns at once)."""
        arm = self._arm

        def job() -> None:
            frame = f"{self.source}/{label}/base"
            for signal, (schema, msgs) in run_messages(result, arm, self.log_step_s, frame).items():
                self._write(f"/{self.source}/{label}/{signal}", schema, msgs)
            self._writer.add_metadata(f"run/{label}", {
                "source": self.source, "engine": result.engine, "control": result.control,
                "payload_kg": repr(result.payload_kg),
                "controller_payload_kg": repr(result.controller_payload_kg), "status": result.status,
                "message": result.message, "wall_time_s": repr(result.wall_time_s), "n_rhs": str(result.n_rhs),
                **({"integration_fallback": str(result.extras["integration_fallback"])}
                   if "integration_fallback" in result.extras else {})})

        self._do(job)

    def add_attachment(self, name: str, media_type: str, data: bytes) -> None:
        """Attach a file (for MuJoCo runs: the generated MJCF)."""
        now = time.time_ns()
        self._do(lambda: self._writer.add_attachment(now, 0, name, media_type, data))

    def add_coefficients(self, coefficients: LoadCoefficients) -> None:
        self._do(lambda: self._write(f"/{self.source}/dlcc/coefficients", "dlcc.LoadCoefficients",
                                     coefficient_messages(coefficients, self.log_step_s)))

    def close(self, status: LogStatus, message: str = "", summary: dict | None = None, wait: bool = True) -> None:
        """Record the final status and summary and finish the file.

        With ``wait=False`` the writer finishes in the background (for example while figures are
        drawn); call :meth:`wait` before the process ends.
        """
        if not self._closed:
            self._closed = True
            meta = {"status": status, "message": message}
            if summary is not None:
                meta["summary_json"] = json.dumps(summary)
            self._do(lambda: self._writer.add_metadata("status", meta))
            self._do(self._writer.finish)
            self._queue.put(None)
        if wait:
            self.wait()

    def wait(self) -> None:
        """Wait until the file is complete; raise if writing failed."""
        if self._thread.is_alive():
            self._thread.join()
        if not self._file.closed:
            sys.setswitchinterval(self._switch_interval)
            try:
                self._file.close()  # the last buffered bytes are written here: a full disk can show only now
            except OSError as err:
                self._error = self._error or err
        if self._error is not None:
            raise OutputError(f"writing the run log {self.path} failed: {self._error}") from self._error

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        """Close as completed, or as interrupted (Ctrl-C) or failed with the error.

        A log the block closed itself keeps that status; closed with ``wait=False`` it goes on
        finishing in the background (:meth:`wait`).
        """
        if exc is None:
            if not self._closed:
                self.close(LogStatus.COMPLETED)
        elif was_interrupted(exc):
            self.close(LogStatus.INTERRUPTED, "stopped by the user (Ctrl-C)")
        else:
            self.close(LogStatus.FAILED, str(exc) if isinstance(exc, DlccError) else f"{type(exc).__name__}: {exc}")
