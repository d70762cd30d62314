"""Replaying run logs: listing, figures from the log alone, resimulation from the embedded case, overlays."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from dlcc.errors import DlccError
from dlcc.log.reader import LogContents, problem_from_log, result_from_log, study_from_log, xy_of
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


def _torque_source(log: LogContents, label: str) -> str:
    """Engine and torque source of the run ``label`` (MuJoCo's runs under the analytic names are its joint-servo
    comparisons: "mujoco, mujoco_joint_servo")."""
    control = log.metadata.get(f"run/{label}", {}).get("control")
    return f"{log.runs()[label]}, {control}" if control else log.runs()[label]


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
            series.append((np.array(ch.log_time_ns) / 1e9, xy_of(ch.messages, "deviation_m")))
        (ta, da), (tb, db) = series
        db_on_a = np.stack([np.interp(ta, tb, db[:, j]) for j in range(2)], axis=1)
        inside = ta <= tb[-1]
        diff = np.hypot(*(da[inside] - db_on_a[inside]).T)
        peak_a = float(np.hypot(*da.T).max())
        stats[label] = {"peak_deviation_a_m": peak_a, "peak_deviation_b_m": float(np.hypot(*db.T).max()),
                        "max_difference_m": float(diff.max()),
                        "rms_difference_m": float(np.sqrt(np.mean(diff**2))),
                        "deviation_nrmse": float(np.sqrt(np.mean(diff**2)) / peak_a) if peak_a > 0 else 0.0}
        ax.plot(ta, np.hypot(*da.T) * 1e3, label="A", lw=1)
        ax.plot(tb, np.hypot(*db.T) * 1e3, "--", label="B", lw=1)
        ax.set_ylabel(f"{label}\n|deviation| [mm]")
        ax.set_title(f"A: {_torque_source(a, label)}, B: {_torque_source(b, label)}", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    # one legend under the panels, where it hides no curve: which log is which
    handles, _ = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, [f"A: {a.path}", f"B: {b.path}"], fontsize=7, loc="outside lower center", ncol=1,
               frameon=False)
    save_figure(fig, out_dir / "deviation_overlay.png")
    return stats


