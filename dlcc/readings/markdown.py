"""The reading search as a section of the reproduction report."""

from __future__ import annotations

import math
from typing import Any

from dlcc.paper import PaperTarget
from dlcc.readings.outcomes import (
    FIGURES,
    MATCH_TOLERANCE,
    WITH_CAPACITY,
    DesignOutcome,
    ReadingSearch,
    binding_matches,
    positive,
)
from dlcc.study import RunLabel, StudyStatus, has_paper_method_capacity


def motor_speed_line(study: Any) -> str:
    """Peak joint rates of the no-load run against the motors' no-load speeds ω_nl = k1 / k2 (eq. 14).

    A joint that must turn faster than ω_nl has U⁺ < 0 (or U⁻ > 0) there: no torque of the needed sign
    is available, whatever the payload.
    """
    import numpy as np

    run = study.runs[RunLabel.NO_LOAD]
    if not run.completed:
        return ""
    rates = np.abs(run.qd[:, study.problem.arm.theta_index]).max(axis=0)
    motors = [lk.motor for lk in study.problem.case.links]
    w_nl = [m.stall_torque_nm / m.speed_coefficient_nm_s_rad if m.speed_coefficient_nm_s_rad > 0 else math.inf
            for m in motors]
    usage = run.torque_usage.max(axis=0)
    parts = [f"joint {i + 1}: |θ̇| up to {r:.3g} rad/s against ω_nl = {w:.3g} rad/s, torque usage {u:.3g}"
             for i, (r, w, u) in enumerate(zip(rates, w_nl, usage, strict=True))]
    return "Motor speeds (case file's readings, no load): " + "; ".join(parts) + "."


def readings_markdown(search: ReadingSearch) -> list[str]:
    """The search as a report section: the grid, the verdict, the closest designs and the full table."""
    n, tg = len(search.designs), search.target
    capable = [d for d in search.designs if d.status in WITH_CAPACITY]
    first = "first option = the case file's" if search.first_is_case_file else \
        "note: the first options together differ from the case file as run here"
    runs = {k: sum(1 for d in search.designs if d.run == k) for k in ("exact", "paper method", "not run")}
    how = f"{runs['exact']} with the paper method and the exact search"
    if runs["paper method"]:
        how += (f", {runs['paper method']} with the paper method only (another initial load on an arm that has a "
                "capacity; its exact figure is the arm's at the first initial load)")
    if runs["not run"]:
        how += f", {runs['not run']} not run (infeasible without load, which no initial load changes)"
    md = [f"**Can any reading reproduce the paper's {tg.dlcc_kg:g} kg ({tg.binding}; the paper: {tg.said})?** "
          f"All {n} combinations of these readings ({first}): {how}. A match is within ±{MATCH_TOLERANCE:.0%} of "
          "the paper's value with the paper's binding constraint.", ""]
    md += [f"- {r.what}{' (paper method only)' if r.paper_method_only else ''}: "
           + " / ".join(o.label for o in r.options) for r in search.readings] + [""]
    counts: dict[str, int] = {}
    for d in search.designs:
        counts[d.status] = counts.get(d.status, 0) + 1
    line = "Outcomes: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + "."
    for key, _, label in FIGURES:
        vals = [d.figures_kg[key] for d in capable if positive(d.figures_kg[key])]
        if vals:
            line += f" {label}: {min(vals):.3g} – {max(vals):.3g} kg."
    md += [line, ""]
    if search.matched:
        md += [f"**Matched** by {len(search.matched)} of {n} designs" + (" (first 8):" if len(search.matched) > 8
                                                                       else ":"), ""]
        for d in search.matched[:8]:
            figs = ", ".join(f"{lab} = {d.figures_kg[k]:.3g} kg ({d.bindings[k]}{_instant(d, k, tg)})"
                             for k, _, lab in FIGURES if k in d.matches)
            md.append(f"- {search.describe(d)} → {figs}")
        md.append("")
    else:
        md += ["**No combination matches.**", ""]
    md += ["Closest designs:", "", "| DLCC figure | value [kg] | vs paper | binding | at t [s] | readings |",
           "|---|---|---|---|---|---|"]
    for key, _, label in FIGURES:
        shown = set()
        for same in (False, True):
            d = search.closest(key, same)
            if d is None or d.labels in shown:
                continue
            shown.add(d.labels)
            v, t = d.figures_kg[key], d.binding_times_s[key]
            md.append(f"| {label}{' (paper binding)' if same else ''} | {v:.3g} | {v / tg.dlcc_kg - 1:+.1%} | "
                      f"{d.bindings[key]}{_instant(d, key, tg)} | {'–' if t is None else f'{t:.3g}'} | "
                      f"{search.describe(d)} |")
    md += ["", *_effect_table(search)]
    md += ["<details><summary>All designs</summary>", "",
           "| " + " | ".join(r.what for r in search.readings) + " | status | C m_e [kg] | (1 + C) m_e [kg] | "
           "exact [kg] | binding (paper method) | binding (exact) |",
           "|" + "---|" * (len(search.readings) + 6)]
    for d in search.designs:
        status = d.status if d.status != StudyStatus.FAILED else "failed: " + d.message[:70]
        md.append("| " + " | ".join(d.labels) + f" | {status} | {_figures(d)} | {d.bindings['dlcc_kg']} | "
                  f"{d.bindings['exact_dlcc_kg']} |")
    md += ["", "</details>", "", f"_Search wall time: {search.wall_time_s:.0f} s._", ""]
    return md


def _instant(d: DesignOutcome, key: str, target: PaperTarget) -> str:
    """Whether the binding instant is the paper's; said only when the binding constraint is."""
    if not binding_matches(d.bindings[key], target):
        return ""
    agrees = d.instant_agrees(key, target)
    return "" if agrees is None else (", at the paper's instant" if agrees else ", not at the paper's instant")


def _effect_table(search: ReadingSearch) -> list[str]:
    """Each reading changed alone, all others as in the case file (read off the full grid, no extra runs)."""
    by_labels = {d.labels: d for d in search.designs}
    base_labels = tuple(r.options[0].label for r in search.readings)
    base = by_labels[base_labels]
    md = ["Effect of each reading alone (all others at their first option):", "",
          "| reading | option | status | C m_e [kg] | (1 + C) m_e [kg] | exact [kg] | binding (exact) |",
          "|---|---|---|---|---|---|---|",
          f"| {'(the case file)' if search.first_is_case_file else '(first options)'} | | {base.status} | "
          f"{_figures(base)} | {base.bindings['exact_dlcc_kg']} |"]
    for i, r in enumerate(search.readings):
        for opt in r.options[1:]:
            d = by_labels[base_labels[:i] + (opt.label,) + base_labels[i + 1:]]
            status = d.status if d.status != StudyStatus.FAILED else "failed: " + d.message[:70]
            md.append(f"| {r.what} | {opt.label} | {status} | {_figures(d)} | {d.bindings['exact_dlcc_kg']} |")
    return md + [""]


def _figures(d: DesignOutcome) -> str:
    """The design's DLCC figures as table cells; none from the paper method where the arm is infeasible without
    load (its eq. 19 value is negative there, not a capacity: the run summaries show none either)."""
    none = not has_paper_method_capacity(d.status)
    return " | ".join("–" if none and k != "exact_dlcc_kg" else _num(d.figures_kg[k]) for k, _, _ in FIGURES)


def _num(v: float | None) -> str:
    return "–" if v is None or not math.isfinite(v) else f"{v:.4g}"
