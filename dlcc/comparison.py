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
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dlcc.capacity import SearchStatus, capacity_ending
from dlcc.coefficients import Binding
from dlcc.files import write_text_atomic
from dlcc.problem import Problem
from dlcc.report import REPORT_POINTER, plain_json
from dlcc.simulation import SimulationResult, TorqueSource
from dlcc.study import RunLabel, StudyResult, StudyStatus, has_paper_method_capacity, run_study

OPEN_LOOP = "rigid_feedforward"
#: What ``compare.json`` says the open loop is.
OPEN_LOOP_TEXT = "rigid-link inverse dynamics of the desired motion with the run's payload, no feedback"
#: The figures whose closed-over-open ratio a comparison gives.
RATIO_FIGURES = ("dlcc_kg", "dlcc_additional_kg", "exact_dlcc_kg", "initial_load_peak_deviation_m")
#: The paper method's DLCC figures (eq. 19 as printed, and the reading (1 + C) m_e).
PAPER_METHOD_FIGURES = ("dlcc_kg", "dlcc_additional_kg")


@dataclass(frozen=True)
class LoopSummary:
    """One loop's figures in a closed/open comparison (``compare.json``'s ``closed_loop``, ``open_loop_result``).

    Attributes
    ----------
    control : TorqueSource
        The torque source: ``closed_loop`` or the open loop's ``rigid_feedforward``.
    status : StudyStatus
    load_coefficient : float
        C of eq. 18.
    dlcc_kg, dlcc_additional_kg : float
        Eq. 19 as printed (C m_e) and the reading (1 + C) m_e [kg]; not a capacity where the arm is infeasible
        without load (:attr:`has_paper_method`).
    binding : Binding
        Where the paper method's C is decided.
    exact_dlcc_kg : float or None
        The exact DLCC [kg] (0 where the arm is infeasible without load; None without the exact search).
    exact_binding : Binding or None
    exact_status : SearchStatus or None
    initial_load_peak_deviation_m : float or None
        Peak end-effector deviation at m_e [m] (None if that run did not complete).
    initial_load_peak_torque_usage : tuple of float or None
        Peak |τ| / bound per joint at m_e.
    initial_load_peak_joint_error_rad : float
        Peak |θ − θ_d| at m_e [rad].
    exact_upper_kg : float or None
        The exact search's smallest infeasible payload [kg] (inf where it stopped at its limit).
    exact_upper_failure : str
        :attr:`dlcc.capacity.ExactCapacity.upper_failure`: why the run there did not complete, if it did not.
    """

    control: TorqueSource
    status: StudyStatus
    load_coefficient: float
    dlcc_kg: float
    dlcc_additional_kg: float
    binding: Binding
    exact_dlcc_kg: float | None
    exact_binding: Binding | None
    exact_status: SearchStatus | None
    initial_load_peak_deviation_m: float | None
    initial_load_peak_torque_usage: tuple[float, ...] | None
    initial_load_peak_joint_error_rad: float
    exact_upper_kg: float | None = None
    exact_upper_failure: str = ""

    @property
    def has_paper_method(self) -> bool:
        """Whether the paper method gives a capacity (:func:`dlcc.study.has_paper_method_capacity`)."""
        return has_paper_method_capacity(self.status)


def loop_summary(study: StudyResult) -> LoopSummary:
    """The figures of one study that a comparison sets side by side."""
    c, e = study.coefficients, study.exact
    loaded = study.runs[RunLabel.INITIAL_LOAD]
    exact_kg = None if e is None else (0.0 if e.status == SearchStatus.INFEASIBLE_WITHOUT_LOAD else e.payload_kg)
    joints = study.problem.arm.theta_index
    return LoopSummary(
        control=loaded.control, status=study.status, load_coefficient=c.coefficient, dlcc_kg=c.dlcc_as_printed_kg,
        dlcc_additional_kg=c.dlcc_additional_kg, binding=c.binding, exact_dlcc_kg=exact_kg,
        exact_binding=None if e is None else e.binding, exact_status=None if e is None else e.status,
        initial_load_peak_deviation_m=loaded.peak_deviation_m if loaded.completed else None,
        initial_load_peak_torque_usage=tuple(loaded.torque_usage.max(axis=0).tolist()) if loaded.completed else None,
        initial_load_peak_joint_error_rad=float(np.abs(
            loaded.q[:, joints] - study.problem.joint_ref[: len(loaded.t_s), 0]).max()),
        exact_upper_kg=None if e is None else e.upper_kg, exact_upper_failure="" if e is None else e.upper_failure)


@dataclass(frozen=True)
class Comparison:
    """The DLCC study closed loop and open loop on one problem (:func:`compare`).

    Attributes
    ----------
    case : str
    closed, opened : StudyResult
        The closed-loop study (the case's controller) and the open loop's (:data:`OPEN_LOOP`).
    closed_loop, open_loop : LoopSummary
        Their figures.
    """

    case: str
    closed: StudyResult = field(repr=False)
    opened: StudyResult = field(repr=False)
    closed_loop: LoopSummary
    open_loop: LoopSummary

    def closed_over_open(self, name: str) -> float | None:
        """Closed over open loop of figure ``name`` (one of :data:`RATIO_FIGURES`); None where either is missing or
        not finite, or the open loop's is 0, for a paper-method figure where either loop has no paper-method
        capacity (two negative eq.-19 values make a ratio that looks like a real one), and for the exact figure where
        either search stopped at its limit (a lower bound: ``not_bracketed``)."""
        if name in PAPER_METHOD_FIGURES and not (self.closed_loop.has_paper_method and self.open_loop.has_paper_method):
            return None
        capped = SearchStatus.NOT_BRACKETED in (self.closed_loop.exact_status, self.open_loop.exact_status)
        if name == "exact_dlcc_kg" and capped:
            return None
        a, b = getattr(self.closed_loop, name), getattr(self.open_loop, name)
        if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)) or b == 0.0:
            return None
        return a / b

    def to_dict(self) -> dict:
        """The content of ``compare.json``."""
        return plain_json({"case": self.case, "open_loop": OPEN_LOOP_TEXT, "closed_loop": self.closed_loop,
                           "open_loop_result": self.open_loop,
                           "closed_over_open": {k: self.closed_over_open(k) for k in RATIO_FIGURES}})


def compare(problem: Problem, exact: bool = True, on_simulation: Callable[[str, SimulationResult], None] | None = None
            ) -> Comparison:
    """Run the DLCC study closed loop and open loop.

    ``on_simulation(label, result)`` is called after every simulation of both studies.
    """
    closed = run_study(problem, exact=exact, on_simulation=on_simulation)
    opened = run_study(problem, exact=exact, control=OPEN_LOOP, on_simulation=on_simulation)
    return Comparison(problem.name, closed, opened, loop_summary(closed), loop_summary(opened))


def write_compare(comparison: Comparison, out_dir: Path) -> list[Path]:
    """compare.json and overlay figures of path, deviation and torques (initial load and exact DLCC)."""
    import matplotlib.pyplot as plt

    from dlcc.plots import save_figure

    closed, opened = comparison.closed, comparison.opened
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [out_dir / "compare.json"]
    write_text_atomic(files[0], json.dumps(comparison.to_dict(), indent=2) + "\n")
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


def compare_table(comparison: Comparison) -> str:
    """The comparison as a text table, with a note on how to read it."""
    c, o = comparison.closed_loop, comparison.open_loop

    def f(x):
        return "-" if x is None else f"{x:.4g}"

    def b(x: Binding | None):
        return "-" if x is None else f"{x.constraint}{' joint ' + str(x.joint) if x.joint else ''} t={x.time_s:.3f}s"

    def paper(s: LoopSummary, name: str) -> str:
        return f(getattr(s, name)) if s.has_paper_method else "none"

    def exact(s: LoopSummary) -> tuple[str, str]:  # (capacity, what ended it)
        upper_kg = float("nan") if s.exact_upper_kg is None else s.exact_upper_kg
        prefix, ending = capacity_ending(s.exact_status, b(s.exact_binding), s.exact_upper_failure, upper_kg,
                                         detail=False)
        return prefix + f(s.exact_dlcc_kg), ending

    (exact_c, ending_c), (exact_o, ending_o) = exact(c), exact(o)

    rows = [("", "closed loop", "open loop", "closed/open"),
            ("DLCC C m_e [kg]", paper(c, "dlcc_kg"), paper(o, "dlcc_kg"), f(comparison.closed_over_open("dlcc_kg"))),
            ("DLCC (1 + C) m_e [kg]", paper(c, "dlcc_additional_kg"), paper(o, "dlcc_additional_kg"),
             f(comparison.closed_over_open("dlcc_additional_kg"))),
            ("exact DLCC [kg]", exact_c, exact_o, f(comparison.closed_over_open("exact_dlcc_kg"))),
            ("binding (paper method)", b(c.binding), b(o.binding), ""),
            ("binding (exact)", ending_c, ending_o, ""),
            ("peak deviation, m_e [m]", f(c.initial_load_peak_deviation_m), f(o.initial_load_peak_deviation_m),
             f(comparison.closed_over_open("initial_load_peak_deviation_m"))),
            ("peak joint error, m_e [rad]", f(c.initial_load_peak_joint_error_rad),
             f(o.initial_load_peak_joint_error_rad), "")]
    w = [max(len(row[i]) for row in rows) for i in range(4)]
    table = "\n".join("  ".join(cell.ljust(w[i]) for i, cell in enumerate(row)) for row in rows)
    return table + "\n" + (
        "reading it: the open loop is rigid-link inverse dynamics of the desired motion applied without feedback. "
        "Under the paper's law the joints follow θ_d exactly and so drive the links with the full joint acceleration, "
        "which is why its deviation is larger and its capacity can be smaller than the open loop's, the reverse of the "
        f"paper's claim: {REPORT_POINTER}, \"Does the paper's conclusion hold here?\".")
