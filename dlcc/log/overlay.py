"""Two run logs side by side: the tip deviation of every run they share, over the time span they share.

What the comparison cannot cover is said, not hidden: where the runs span different times (a shorter or a diverged
run, a truncated log), they are compared over the common span only, on the samples of the coarser one (the finer
interpolated onto them), and a note says so; where the logs embed different case files, a note says that too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dlcc.errors import DlccError
from dlcc.log.reader import LogContents, xy_of


@dataclass(frozen=True)
class RunDifference:
    """The tip deviations of one run in logs A and B, compared over ``compared_from_s``–``compared_to_s``.

    Attributes
    ----------
    peak_deviation_a_m, peak_deviation_b_m : float
        Peak |deviation| [m] of each log's run over its whole span.
    max_difference_m, rms_difference_m : float
        Of |deviation A − deviation B| [m] over the compared samples.
    deviation_nrmse : float
        ``rms_difference_m`` over ``peak_deviation_a_m`` (0 where both are 0; NaN where a deviation is not finite).
    compared_from_s, compared_to_s : float
        The common time span [s].
    samples : int
        Samples compared (the coarser log's within the span).
    """

    peak_deviation_a_m: float
    peak_deviation_b_m: float
    max_difference_m: float
    rms_difference_m: float
    deviation_nrmse: float
    compared_from_s: float
    compared_to_s: float
    samples: int


@dataclass(frozen=True)
class Overlay:
    """The comparison of two logs: each shared run's :class:`RunDifference`, what it leaves out, and the figure."""

    runs: dict[str, RunDifference]
    notes: list[str] = field(default_factory=list)
    figure: Path | None = None


def _deviation(log: LogContents, label: str) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] (k,) and tip deviations [m] (k, 2) of the run ``label`` in ``log``."""
    ch = log.channels[f"/{log.runs()[label]}/{label}/end_effector"]
    return np.array(ch.log_time_ns) / 1e9, xy_of(ch.messages, "deviation_m")


def compare_run(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> RunDifference | None:
    """Compare two deviation series (times (k,) [s], deviations (k, 2) [m]) over their common span; None if they
    share fewer than two samples."""
    (ta, da), (tb, db) = a, b
    lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1])
    in_a, in_b = (ta >= lo) & (ta <= hi), (tb >= lo) & (tb <= hi)
    if min(in_a.sum(), in_b.sum()) < 2:
        return None
    # on the coarser series' samples, the finer interpolated onto them
    (t, d), (t_other, d_other) = ((ta, da), (tb, db)) if in_a.sum() <= in_b.sum() else ((tb, db), (ta, da))
    inside = (t >= lo) & (t <= hi)
    other = np.stack([np.interp(t[inside], t_other, d_other[:, j]) for j in range(2)], axis=1)
    diff = np.hypot(*(d[inside] - other).T)
    peak_a = float(np.hypot(*da.T).max())
    rms = float(np.sqrt(np.mean(diff**2)))
    nrmse = rms / peak_a if peak_a > 0 else (0.0 if peak_a == 0.0 and rms == 0.0 else float("nan"))  # NaN stays
    return RunDifference(peak_a, float(np.hypot(*db.T).max()), float(diff.max()), rms, nrmse, float(lo), float(hi),
                         int(inside.sum()))


def _case_note(a: LogContents, b: LogContents) -> list[str]:
    """A note where the two logs embed different case files."""
    ca, cb = a.metadata.get("case", {}), b.metadata.get("case", {})
    if ca.get("name") != cb.get("name"):
        return [f"the logs are of different cases: A of {ca.get('name')!r}, B of {cb.get('name')!r}"]
    if ca.get("toml") != cb.get("toml"):
        return [f"the logs embed different case files (both named {ca.get('name')!r})"]
    return []


def overlay(a: LogContents, b: LogContents, out_dir: Path) -> Overlay:
    """Compare the deviation of every run the two logs share; writes ``out_dir/deviation_overlay.png``.

    Raises
    ------
    DlccError
        If the logs share no run.
    """
    common = sorted(set(a.runs()) & set(b.runs()))
    if not common:
        raise DlccError(f"the logs share no run: {sorted(a.runs())} vs {sorted(b.runs())}")
    notes = _case_note(a, b)
    series = {label: (_deviation(a, label), _deviation(b, label)) for label in common}
    runs: dict[str, RunDifference] = {}
    for label, (sa, sb) in series.items():
        found = compare_run(sa, sb)
        spans = f"A spans t = {sa[0][0]:.4g}–{sa[0][-1]:.4g} s ({len(sa[0])} samples), " \
                f"B {sb[0][0]:.4g}–{sb[0][-1]:.4g} s ({len(sb[0])})"
        if found is None:
            notes.append(f"{label}: not compared, the runs share fewer than two samples in time ({spans})")
            continue
        runs[label] = found
        # a log thinned to every k-th sample ends up to k - 1 samples before the full run: within one coarse step
        step = max(np.median(np.diff(s[0])) if len(s[0]) > 1 else 0.0 for s in (sa, sb))
        if abs(sa[0][-1] - sb[0][-1]) >= 0.999 * step or abs(sa[0][0] - sb[0][0]) >= 0.999 * step:
            notes.append(f"{label}: compared over t = {found.compared_from_s:.4g}–{found.compared_to_s:.4g} s "
                         f"only ({spans})")
    figure = _draw(a, b, series, out_dir)
    return Overlay(runs, notes, figure)


def _torque_source(log: LogContents, label: str) -> str:
    """Engine and torque source of the run ``label`` (MuJoCo's runs under the analytic names are its joint-servo
    comparisons: "mujoco, mujoco_joint_servo")."""
    control = log.metadata.get(f"run/{label}", {}).get("control")
    return f"{log.runs()[label]}, {control}" if control else log.runs()[label]


def _draw(a: LogContents, b: LogContents, series: dict, out_dir: Path) -> Path:
    """The |deviation| of every shared run, A against B, one panel each."""
    import matplotlib.pyplot as plt

    from dlcc.plots import save_figure

    out_dir.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(series), 1, figsize=(7, 2.6 * len(series)), squeeze=False)
    for ax, (label, ((ta, da), (tb, db))) in zip(axes[:, 0], series.items(), strict=True):
        ax.plot(ta, np.hypot(*da.T) * 1e3, label="A", lw=1)
        ax.plot(tb, np.hypot(*db.T) * 1e3, "--", label="B", lw=1)
        ax.set_ylabel(f"{label}\n|deviation| [mm]")
        ax.set_title(f"A: {_torque_source(a, label)}, B: {_torque_source(b, label)}", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    # one legend under the panels, where it hides no curve: which log is which
    handles, _ = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, [f"A: {a.path}", f"B: {b.path}"], fontsize=7, loc="outside lower center", ncol=1,
               frameon=False)
    return save_figure(fig, out_dir / "deviation_overlay.png")
