"""Closed loop against the open-loop baseline (the paper's comparison with its reference [9]).

The open-loop baseline is rigid-link inverse dynamics of the desired motion, including each run's
payload, applied with no feedback (``control="rigid_feedforward"``). The other open-loop variant,
the finite-element model's own torques for the carried payload, is not a baseline: with the same
model it reproduces the closed loop exactly (``tests/test_closed_loop.py``), so any difference
the paper reports between closed and open loop must come from a model that ignores the
flexibility in the torques, which is what the rigid feed-forward does.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from dlcc.files import write_text_atomic
from dlcc.problem import Problem
from dlcc.report import REPORT_POINTER, plain_json, result_dict
from dlcc.simulation import SimulationResult
from dlcc.study import RunLabel, StudyResult, run_study

OPEN_LOOP = "rigid_feedforward"


def _summary(study: StudyResult) -> dict:
    r = result_dict(study)
    loaded = study.runs[RunLabel.INITIAL_LOAD]
    return {
        "control": loaded.control, "status": r["status"], "load_coefficient": r["load_coefficient"],
        "dlcc_kg": r["dlcc_kg"], "dlcc_additional_kg": r["dlcc_additional_kg"], "binding": r["binding"],
        "exact_dlcc_kg": r["exact_dlcc_kg"], "exact_binding": r["exact"]["binding"] if r["exact"] else None,
        "exact_status": r["exact"]["status"] if r["exact"] else None,
        "initial_load_peak_deviation_m": loaded.peak_deviation_m if loaded.completed else None,
        "initial_load_peak_torque_usage": loaded.torque_usage.max(axis=0).tolist() if loaded.completed else None,
        "initial_load_peak_joint_error_rad": float(np.abs(
            loaded.q[:, study.problem.arm.theta_index] - study.problem.joint_ref[: len(loaded.t_s), 0]).max()),
    }


def _ratio(a, b):
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and b not in (0, 0.0):
        return a / b
    return None


def compare(problem: Problem, exact: bool = True, on_simulation: Callable[[str, SimulationResult], None] | None = None
            ) -> tuple[dict, StudyResult, StudyResult]:
    """Run the DLCC study closed loop and open loop; returns (compare.json content, both studies).

    ``on_simulation(label, result)`` is called after every simulation of both studies.
    """
    closed = run_study(problem, exact=exact, on_simulation=on_simulation)
    opened = run_study(problem, exact=exact, control=OPEN_LOOP, on_simulation=on_simulation)
    c, o = _summary(closed), _summary(opened)
    out = {
        "case": problem.name,
        "open_loop": "rigid-link inverse dynamics of the desired motion with the run's payload, no feedback",
        "closed_loop": c, "open_loop_result": o,
        "closed_over_open": {k: _ratio(c[k], o[k]) for k in
                             ("dlcc_kg", "dlcc_additional_kg", "exact_dlcc_kg", "initial_load_peak_deviation_m")},
    }
    return plain_json(out), closed, opened


def write_compare(result: dict, closed: StudyResult, opened: StudyResult, out_dir: Path) -> list[Path]:
    """compare.json and overlay figures of path, deviation and torques (initial load and exact DLCC)."""
    import matplotlib.pyplot as plt

    from dlcc.plots import save_figure

    out_dir.mkdir(parents=True, exist_ok=True)
    files = [out_dir / "compare.json"]
    write_text_atomic(files[0], json.dumps(result, indent=2) + "\n")
    pairs = [("closed loop", "tab:blue", closed), ("open loop (rigid feed-forward)", "tab:red", opened)]
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    r0 = closed.runs[RunLabel.INITIAL_LOAD]
    ax.plot(*r0.desired_tip_m.T, "k-", lw=2.5, alpha=0.35, label="desired")
    for name, color, s in pairs:
        ax.plot(*s.runs[RunLabel.INITIAL_LOAD].tip_m.T, color=color, lw=1, label=f"{name}, initial load")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=8)
    ax.set_title(f"{closed.problem.name}: end-effector path")
    files.append(save_figure(fig, out_dir / "compare_path.png"))
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for name, color, s in pairs:
        for key, style in ((RunLabel.INITIAL_LOAD, "-"), (RunLabel.EXACT_DLCC, "--")):
            r = s.runs.get(key)
            if r is not None and r.completed:
                ax.plot(r.t_s, r.deviation_norm_m * 1e3, color=color, ls=style, lw=1,
                        label=f"{name}, {key.replace('_', ' ')} {r.payload_kg:.3f} kg")
    ax.axhline(closed.problem.case.dlcc.accuracy_bound_m * 1e3, color="k", ls=":", label="bound R_p")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|tip − desired| [mm]")
    ax.legend(fontsize=7)
    ax.set_title(f"{closed.problem.name}: deviation, closed vs open loop")
    files.append(save_figure(fig, out_dir / "compare_deviation.png"))
    for j in range(closed.problem.arm.n_links):
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        for name, color, s in pairs:
            r = s.runs[RunLabel.INITIAL_LOAD]
            ax.plot(r.t_s, r.torque_nm[:, j], color=color, lw=1, label=f"{name}, initial load")
        ax.plot(r0.t_s, r0.upper_bound_nm[:, j], "k--", lw=0.8, label="U± (closed loop)")
        ax.plot(r0.t_s, r0.lower_bound_nm[:, j], "k--", lw=0.8)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"τ{j + 1} [N·m]")
        ax.legend(fontsize=7)
        ax.set_title(f"{closed.problem.name}: torque of joint {j + 1}")
        files.append(save_figure(fig, out_dir / f"compare_torque_joint{j + 1}.png"))
    return files


def compare_table(result: dict) -> str:
    c, o, r = result["closed_loop"], result["open_loop_result"], result["closed_over_open"]

    def f(x):
        return "-" if x is None else (f"{x:.4g}" if isinstance(x, (int, float)) else str(x))

    def b(x):
        return "-" if not x else f"{x['constraint']}{' joint ' + str(x['joint']) if x.get('joint') else ''} " \
                                  f"t={x['time_s']:.3f}s"

    rows = [("", "closed loop", "open loop", "closed/open"),
            ("DLCC C m_e [kg]", f(c["dlcc_kg"]), f(o["dlcc_kg"]), f(r["dlcc_kg"])),
            ("DLCC (1 + C) m_e [kg]", f(c["dlcc_additional_kg"]), f(o["dlcc_additional_kg"]),
             f(r["dlcc_additional_kg"])),
            ("exact DLCC [kg]", f(c["exact_dlcc_kg"]), f(o["exact_dlcc_kg"]), f(r["exact_dlcc_kg"])),
            ("binding (paper method)", b(c["binding"]), b(o["binding"]), ""),
            ("binding (exact)", b(c["exact_binding"]), b(o["exact_binding"]), ""),
            ("peak deviation, m_e [m]", f(c["initial_load_peak_deviation_m"]), f(o["initial_load_peak_deviation_m"]),
             f(r["initial_load_peak_deviation_m"])),
            ("peak joint error, m_e [rad]", f(c["initial_load_peak_joint_error_rad"]),
             f(o["initial_load_peak_joint_error_rad"]), "")]
    w = [max(len(row[i]) for row in rows) for i in range(4)]
    table = "\n".join("  ".join(cell.ljust(w[i]) for i, cell in enumerate(row)) for row in rows)
    return table + "\n" + (
        "reading it: the open loop is rigid-link inverse dynamics of the desired motion applied without feedback. "
        "Under the paper's law the joints follow θ_d exactly and so drive the links with the full joint acceleration, "
        "which is why its deviation is larger and its capacity can be smaller than the open loop's, the reverse of the "
        f"paper's claim: {REPORT_POINTER}, \"Does the paper's conclusion hold here?\".")
