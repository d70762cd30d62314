"""Figures like the paper's figs. 4–14 (and 19, 23) from a study result."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dlcc.figure_workers import FigureWorkers  # noqa: E402
from dlcc.study import RunLabel, StudyResult  # noqa: E402
from fem_model.shapes import link_points  # noqa: E402

_STYLE = {RunLabel.NO_LOAD: ("no load", "tab:gray", "-"),
          RunLabel.INITIAL_LOAD: ("initial load", "tab:blue", "-"),
          RunLabel.PAPER_DLCC: ("paper DLCC (C m_e)", "tab:orange", "--"),
          RunLabel.EXACT_DLCC: ("exact DLCC", "tab:red", "-")}


def _title(study: StudyResult) -> str:
    """The case's name, and its controller when it is not the paper's."""
    ctrl = study.problem.case.control.type
    return study.problem.name + ("" if ctrl == "feedback_linearization" else f" under {ctrl}")


def _label(study: StudyResult, key: str) -> str:
    return f"{_STYLE[key][0]}, {study.runs[key].payload_kg:.3f} kg"


def _reference_run(study: StudyResult, prefer: str = RunLabel.INITIAL_LOAD):
    """The run whose desired path and bounds a figure draws (any run when that one is missing)."""
    return study.runs.get(prefer) or study.runs.get(RunLabel.INITIAL_LOAD) or next(iter(study.runs.values()))


def _runs(study: StudyResult, keys: tuple[str, ...]):
    for k in keys:
        r = study.runs.get(k)
        if r is not None and r.completed:
            yield k, r


def plot_study(study: StudyResult, out_dir: Path, workers: int | None = None) -> list[Path]:
    """Write all figures of a study into ``out_dir``; returns the files written.

    Works on partial studies too (a replayed truncated log): figures whose data is
    missing are skipped. The figures are drawn on ``workers`` processes (default: one per core, at most 7;
    :class:`dlcc.figure_workers.FigureWorkers`, which ``dlcc run`` starts before its study).
    """
    with FigureWorkers(workers) as figures:
        return figures.draw(study, out_dir)


def figure_drawers(study: StudyResult) -> list[Callable[[StudyResult, Path], Path]]:
    """The figures of a study, in order, each a function (study, folder) -> file."""
    drawers: list[Callable[[StudyResult, Path], Path]] = [_path, _deviation, _flexural]
    if study.coefficients is not None:
        drawers.append(_coefficients)
    drawers += [partial(_torque, j=j) for j in range(study.problem.arm.n_links)]
    drawers.append(_joints)
    return drawers


def figure_costs(study: StudyResult) -> list[float]:
    """The relative drawing time of each of :func:`figure_drawers`' figures: the flexural figure (two axes per
    link) about as much as one single-axes figure per link (case 1: 0.37–0.52 s against 0.20–0.27 s), the others
    alike."""
    return [float(study.problem.arm.n_links) if d is _flexural else 1.0 for d in figure_drawers(study)]


#: Resolution of the PNG figures [dots per inch].
FIGURE_DPI = 120
#: zlib level of the PNG files: 3 writes them in about half the time of PIL's default 6 (12-14 ms against 25 ms
#: per figure here) for files about 5 % larger; the pixels are the same.
PNG_COMPRESS_LEVEL = 3


def save_figure(fig, path: Path) -> Path:
    """Lay out (constrained: legends outside the axes included), write at :data:`FIGURE_DPI` and close a figure.

    The constrained layout is computed once, at the file's resolution, and then taken off the figure before it is
    written: ``savefig`` on a figure that still has a layout engine draws it twice, once without rendering to lay
    it out and once to write it. The pixels are the same (tested); the drawing takes about 13 % less time. A figure
    with a colorbar must be made with ``layout="constrained"`` (the constrained engine cannot lay out a colorbar
    that took its room from the axes' grid). The figure is closed even if writing it fails.
    """
    try:
        fig.set_dpi(FIGURE_DPI)
        fig.set_layout_engine("constrained")
        fig.get_layout_engine().execute(fig)
        fig.set_layout_engine(None)
        fig.savefig(path, dpi=FIGURE_DPI, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    finally:
        plt.close(fig)
    return path


def legend_below(ax, columns: int = 3) -> None:
    """The legend under the axes, where it cannot hide the curves (the paths and deviations fill the plot)."""
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=columns, frameon=False)


def figure_legend_below(fig, ax, columns: int = 3) -> None:
    """One legend for a grid of axes (the entries of ``ax``), under the whole figure where it hides no curve."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="outside lower center", ncol=columns, frameon=False)


def _path(study: StudyResult, out: Path) -> Path:
    """Figs. 4, 11, 16, 20, 26: desired and actual end-effector path."""
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    r0 = _reference_run(study)
    ax.plot(*r0.desired_tip_m.T, "k-", lw=2.5, alpha=0.35, label="desired")
    for k, r in _runs(study, (RunLabel.INITIAL_LOAD, RunLabel.EXACT_DLCC, RunLabel.PAPER_DLCC)):
        ax.plot(*r.tip_m.T, color=_STYLE[k][1], ls=_STYLE[k][2], lw=1, label=_label(study, k))
    base = study.problem.base_ref
    ax.plot(base[:, 0], base[:, 1], ":", color="tab:green", label="base")
    draw_arm(ax, study, r0)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{_title(study)}: end-effector path")
    legend_below(ax)
    return save_figure(fig, out / "path.png")


#: Instants at which the path figure draws the arm (as the paper's figs. 4 and 11 do).
ARM_SNAPSHOTS = 6


def draw_arm(ax, study: StudyResult, run) -> None:
    """The deformed arm of ``run`` at :data:`ARM_SNAPSHOTS` instants, lighter to darker, base as a square."""
    arm = study.problem.arm_with_payload(run.payload_kg)
    rows = np.linspace(0, len(run.t_s) - 1, ARM_SNAPSHOTS).astype(int)
    for n, i in enumerate(rows):
        shade = str(0.75 - 0.6 * n / max(len(rows) - 1, 1))
        for k, pts in enumerate(link_points(arm, run.q[i], np.linspace(0.0, 1.0, 21))):
            ax.plot(pts[:, 0], pts[:, 1], "-", color=shade, lw=1.6,
                    label=f"arm at t = {run.t_s[rows[0]]:.2g}…{run.t_s[rows[-1]]:.2g} s"
                    if n == len(rows) - 1 and k == 0 else None)
        ax.plot(run.q[i, 0], run.q[i, 1], "s", color=shade, ms=5)


def _deviation(study: StudyResult, out: Path) -> Path:
    """Fig. 12: deviation from the desired path, with the accuracy bound."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    peak_mm = 0.0
    for k, r in _runs(study, (RunLabel.NO_LOAD, RunLabel.INITIAL_LOAD, RunLabel.PAPER_DLCC, RunLabel.EXACT_DLCC)):
        ax.plot(r.t_s, r.deviation_norm_m * 1e3, color=_STYLE[k][1], ls=_STYLE[k][2], lw=1,
                label=_label(study, k))
        peak_mm = max(peak_mm, float(np.nanmax(r.deviation_norm_m, initial=0.0)) * 1e3)
    bound_mm = study.problem.case.dlcc.accuracy_bound_m * 1e3
    if peak_mm >= OFF_SCALE_BOUND * bound_mm:
        ax.axhline(bound_mm, color="k", ls="--", lw=1, label="bound R_p")
    else:  # drawn, it would squeeze every curve into the bottom of the axes (case 2: 1.3 mm under 30 mm)
        ax.plot([], [], color="k", ls="--", lw=1, label=f"bound R_p = {bound_mm:.3g} mm, above the axes")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|tip − desired| [mm]")
    ax.set_title(f"{_title(study)}: end-effector deviation")
    legend_below(ax)
    return save_figure(fig, out / "deviation.png")


#: The deviation figure draws the accuracy bound where the largest deviation drawn is at least this fraction of
#: it, and names it in the legend otherwise.
OFF_SCALE_BOUND = 0.25


def _torque(study: StudyResult, out: Path, j: int) -> Path:
    """Figs. 5, 6, 13, 14, 17, 18, 21: joint torque with its bounds."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for k, r in _runs(study, (RunLabel.NO_LOAD, RunLabel.INITIAL_LOAD, RunLabel.PAPER_DLCC, RunLabel.EXACT_DLCC)):
        ax.plot(r.t_s, r.torque_nm[:, j], color=_STYLE[k][1], ls=_STYLE[k][2], lw=1,
                label=_label(study, k))
    ref = _reference_run(study, prefer=RunLabel.EXACT_DLCC)
    ax.plot(ref.t_s, ref.upper_bound_nm[:, j], "k--", lw=0.8, label="U⁺, U⁻ (eq. 14)")
    ax.plot(ref.t_s, ref.lower_bound_nm[:, j], "k--", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"τ{j + 1} [N·m]")
    ax.set_title(f"{_title(study)}: torque of joint {j + 1}")
    legend_below(ax)
    return save_figure(fig, out / f"torque_joint{j + 1}.png")


def _joints(study: StudyResult, out: Path) -> Path:
    """Figs. 24, 25: joint angles, desired (inverse kinematics of the path) and actual."""
    n = study.problem.arm.n_links
    fig, axes = plt.subplots(n, 1, figsize=(6.4, 2.6 * n), sharex=True, squeeze=False)
    ref = study.problem.joint_ref
    for j in range(n):
        ax = axes[j, 0]
        ax.plot(study.problem.t_s, np.degrees(ref[:, 0, j]), "k-", lw=2.5, alpha=0.35, label="desired θ_d")
        for k, r in _runs(study, (RunLabel.INITIAL_LOAD, RunLabel.EXACT_DLCC)):
            ax.plot(r.t_s, np.degrees(r.q[:, study.problem.arm.theta_index[j]]), color=_STYLE[k][1],
                    ls=_STYLE[k][2], lw=1, label=_label(study, k))
        ax.set_ylabel(f"θ{j + 1} [deg]")
    figure_legend_below(fig, axes[0, 0])
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"{_title(study)}: joint angles")
    return save_figure(fig, out / "joints.png")


def _flexural(study: StudyResult, out: Path) -> Path:
    """Figs. 7–10: tip deflection and tip slope of every link (initial load)."""
    arm = study.problem.arm
    fig, axes = plt.subplots(arm.n_links, 2, figsize=(8.0, 2.6 * arm.n_links), squeeze=False)
    for i in range(arm.n_links):
        s = arm.link_flex_slice(i)
        for k, r in _runs(study, (RunLabel.INITIAL_LOAD, RunLabel.EXACT_DLCC)):
            axes[i, 0].plot(r.t_s, r.q[:, s.stop - 2] * 1e3, color=_STYLE[k][1], lw=0.8,
                            label=_label(study, k))
            axes[i, 1].plot(r.t_s, r.q[:, s.stop - 1] * 1e3, color=_STYLE[k][1], lw=0.8)
        axes[i, 0].set_ylabel(f"link {i + 1} tip deflection [mm]")
        axes[i, 1].set_ylabel(f"link {i + 1} tip slope [mrad]")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    figure_legend_below(fig, axes[0, 0])
    fig.suptitle(f"{_title(study)}: flexural variables")
    return save_figure(fig, out / "flexural.png")


def _coefficients(study: StudyResult, out: Path) -> Path:
    """Figs. 19, 23: load coefficients C_p, C_a and C along the path."""
    c = study.coefficients
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    finite = c.combined[np.isfinite(c.combined)]
    # C is −∞ where the initially loaded run is already beyond a bound that the load does not move (dlcc.coefficients)
    if np.isfinite(c.coefficient):
        scale, pool = abs(c.coefficient), np.append(finite, c.coefficient)
    else:
        scale, pool = float(np.abs(finite).max(initial=1.0)), (finite if finite.size else np.ones(1))
    top = max(5.0 * scale, 1.0, np.percentile(pool, 20) * 3)
    if not np.all(np.isposinf(c.accuracy)):  # a limit somewhere (eq. 12)
        ax.plot(c.t_s, np.clip(c.accuracy, -top, top), color="tab:purple", lw=1, label="C_p (eq. 12)")
    for j in range(c.torque.shape[1]):
        ax.plot(c.t_s, np.clip(c.torque[:, j], -top, top), lw=1, label=f"C_a joint {j + 1} (eq. 17)")
    ax.plot(c.t_s, np.clip(c.combined, -top, top), "k-", lw=1.8, alpha=0.6, label="C_j (eq. 18)")
    shown = float(np.clip(c.coefficient, -top, top))
    ax.plot([c.binding.time_s], [shown], "ro", label=f"C = {c.coefficient:.3g}")
    ax.set_ylim(min(0.0, shown * 1.2), top)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("load coefficient [-]")
    ax.set_title(f"{_title(study)}: load coefficients (clipped at {top:.3g})")
    legend_below(ax)
    return save_figure(fig, out / "coefficients.png")
