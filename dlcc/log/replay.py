"""Replaying run logs: listing, figures from the log alone, resimulation from the embedded case (two logs side by
side: :mod:`dlcc.log.overlay`)."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from dlcc.errors import DlccError
from dlcc.log.reader import LogContents, problem_from_log, result_from_log, study_from_log
from dlcc.problem import Problem
from dlcc.simulation import SimulationResult, simulate

#: ``rerun(log, problem, payload_kg, run metadata) -> SimulationResult`` of one engine's logged run.
Resimulator = Callable[["LogContents", Problem, float, dict], SimulationResult]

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
