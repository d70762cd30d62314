"""The reproduction report: the paper's three case studies, closed vs open loop, and sensitivities.

``dlcc report --out docs`` regenerates ``docs/reproduction.md`` (and its figures in
``docs/figures/``) from the shipped case files ``models/case{1,2,3}.toml``. Every number in it comes
from that command.
"""

from __future__ import annotations

import time
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from dlcc.case import Case, load_case, parse_case, resolve_case_path
from dlcc.compare import compare, write_compare
from dlcc.errors import DlccError
from dlcc.files import write_text_atomic
from dlcc.plots import plot_study
from dlcc.problem import build_problem
from dlcc.readings import (
    FIGURE_LABELS,
    FIGURES,
    MATCH_TOLERANCE,
    DesignOutcome,
    ReadingSearch,
    motor_speed_line,
    readings_markdown,
    search_readings,
)
from dlcc.sweep import run_sweep

#: The paper's figures 4–26 and the files of ``figures/<case>/`` that show the same quantity.
PAPER_FIGURES = [
    ("4", "case1", "path.png", "desired and actual end-effector path, initial load"),
    ("5, 6", "case1", "torque_joint1.png, torque_joint2.png", "joint torques without and with the initial load, "
     "with U± (our figures add the DLCC runs)"),
    ("7–10", "case1", "flexural.png", "tip deflection and slope of both links (u3, u4, w3, w4)"),
    ("11", "case1", "path.png", "path with the maximum load (our `exact DLCC` and `paper DLCC` curves)"),
    ("12", "case1", "deviation.png", "deviation from the desired path, with the bound"),
    ("13, 14", "case1", "torque_joint1.png, torque_joint2.png", "joint torques with the maximum load"),
    ("15", "case2", "path.png", "case-2 path and base path (no drawing of the arm)"),
    ("16", "case2", "path.png", "path with the initial load"),
    ("17, 18", "case2", "torque_joint1.png, torque_joint2.png", "joint torques without and with the initial load"),
    ("19", "case2", "coefficients.png", "DLCC (load coefficients) along the path"),
    ("20", "case2", "path.png", "path with the maximum load"),
    ("21", "case2", "torque_joint1.png", "first-joint torque with the maximum load"),
    ("22", "case3", "path.png", "case-3 path and base path (no drawing of the arm)"),
    ("23", "case3", "coefficients.png", "DLCC (load coefficients) along the path"),
    ("24, 25", "case3", "joints.png", "joint angles"),
    ("26", "case3", "path.png, deviation.png", "desired and actual path; deviation against the 50 mm bound"),
]

#: What the paper reports (closed loop), sections 5-1 to 5-3.
PAPER = {
    "case1": "1.37 kg, torque-bound (joint 1 near t = 0.5 s)",
    "case2": "0.25 kg, torque-bound (joint 2 at the end); same as open loop",
    "case3": "0.77 kg, accuracy-bound (jumps near t = 0.45 s and 1.4 s); 43 % above open loop",
}

SENSITIVITY = [
    ("links.*.damping_ratio", [0.0, 0.01, 0.02, 0.05, 0.10], "modal damping ratio of every link mode"),
    ("path.elbow", ["up", "down"], "elbow branch of the inverse kinematics"),
    ("links.*.n_elements", [1, 2, 3], "finite elements per link"),
]


def _fmt(v: Any, digits: int = 4) -> str:
    if v is None or v == "":
        return "–"
    try:
        return f"{float(v):.{digits}g}"
    except (TypeError, ValueError):
        return str(v)


def _binding(b: dict | None) -> str:
    if not b:
        return "–"
    where = f" joint {b['joint']}" if b.get("joint") else ""
    return f"{b['constraint']}{where}, t = {float(b['time_s']):.3f} s"


def _assumptions(name: str) -> list[str]:
    lines = resolve_case_path(name).read_text().splitlines()
    out, current = [], None
    for line in lines:
        s = line.strip()
        if "ASSUMPTION" in s or s.startswith("# *"):
            field = "" if s.startswith("#") else s.split("#", 1)[0].split("=")[0].strip()
            current = s.split("#", 1)[1].lstrip("# ").strip()
            out.append(f"`{field}`: {current}" if field else current)
        elif current is not None and s.startswith("#") and not s.startswith("# *") and s.lstrip("# ").strip():
            out[-1] += " " + s.lstrip("# ").strip()
        else:
            current = None
    return out


def _load(name: str, duration_override_s: float | None) -> tuple[Case, str, dict]:
    """A shipped case, its text and its dict, with the duration overridden for quick checks."""
    case, text = load_case(name)
    data = tomllib.loads(text)
    if duration_override_s is not None:
        data["path"]["duration_s"] = duration_override_s
        case = parse_case(data)
    return case, text, data


def report_stages(cases: tuple[str, ...], reading_search: bool = True, controllers: bool = True) -> int:
    """Number of stages :func:`build_report` announces through ``on_stage``."""
    per_case = 1 + len(SENSITIVITY) + int(reading_search) + int(controllers)
    return len(cases) * per_case + 1  # + the mismatch study of all cases


def build_report(out_dir: Path, cases: tuple[str, ...] = ("case1", "case2", "case3"), workers: int | None = None,
                 duration_override_s: float | None = None, reading_search: bool = True,
                 controllers: bool = True, on_stage: Callable[[str], None] | None = None) -> Path:
    """Run everything and write ``out_dir/reproduction.md``; figures go to ``out_dir/figures/<case>/``.

    ``reading_search=False`` leaves out the search over the paper's open readings (:mod:`dlcc.readings`);
    ``controllers=False`` the section on the other controllers, analytic and on MuJoCo
    (:mod:`mujoco_sim.controller_study`). ``on_stage(name)`` is called as each of the
    :func:`report_stages` stages begins (progress).
    """
    stage = on_stage or (lambda name: None)
    t0 = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    md: list[str] = ["# Reproduction of Korayem & Firouzy: closed-loop DLCC of mobile-base flexible-link arms", "",
                     f"Generated by `dlcc report --out {out_dir}` from the case files "
                     + ", ".join(f"`models/{c}.toml`" for c in cases) + ". Figures are written to "
                     f"`{out_dir}/figures/` by the same command (generated output, not kept in git).", ""]
    md += ["The open loop of the comparison is rigid-link inverse dynamics of the desired motion with the run's "
           "payload, applied without feedback. The paper's reference [9] computed its open-loop DLCC with "
           "finite-element inverse dynamics, whose details the paper does not give; the same finite-element model's "
           "torques replayed on that model (`control=\"fe_feedforward\"`) reproduce the closed loop exactly "
           "(tested), so they cannot show a closed/open difference. The rigid feed-forward is the open loop whose "
           "model ignores the flexibility: what feedback adds over it is what the comparison below measures.", ""]
    verdicts, searches, open_exact, controller_rows = [], [], {}, []
    for name in cases:
        case, text, data = _load(name, duration_override_s)
        problem = build_problem(case, text)
        fig_dir = out_dir / "figures" / name
        stage(f"{name}: closed and open loop")
        result, closed, opened = compare(problem)
        write_compare(result, closed, opened, fig_dir)
        plot_study(closed, fig_dir)
        c, o, r = result["closed_loop"], result["open_loop_result"], result["closed_over_open"]
        md += [f"## {name}: {case.description}", "",
               f"Paper: {PAPER.get(name, '–')}.", "",
               "| | closed loop | open loop (rigid feed-forward) | closed / open |", "|---|---|---|---|",
               f"| DLCC, eq. 19 as printed (C m_e) | {_fmt(c['dlcc_kg'])} kg | {_fmt(o['dlcc_kg'])} kg | "
               f"{_fmt(r['dlcc_kg'], 3)} |",
               f"| DLCC, reading (1 + C) m_e | {_fmt(c['dlcc_additional_kg'])} kg | {_fmt(o['dlcc_additional_kg'])} kg"
               f" | {_fmt(r['dlcc_additional_kg'], 3)} |",
               f"| exact DLCC (simulation, ±1e-3 kg) | {_fmt(c['exact_dlcc_kg'])} kg | {_fmt(o['exact_dlcc_kg'])} kg |"
               f" {_fmt(r['exact_dlcc_kg'], 3)} |",
               f"| binding, paper method | {_binding(c['binding'])} | {_binding(o['binding'])} | |",
               f"| binding, exact | {_binding(c['exact_binding'])} | {_binding(o['exact_binding'])} | |",
               f"| peak deviation at m_e | {_fmt(c['initial_load_peak_deviation_m'])} m | "
               f"{_fmt(o['initial_load_peak_deviation_m'])} m | {_fmt(r['initial_load_peak_deviation_m'], 3)} |",
               f"| peak joint error at m_e | {_fmt(c['initial_load_peak_joint_error_rad'])} rad | "
               f"{_fmt(o['initial_load_peak_joint_error_rad'])} rad | |", ""]
        idyn = closed.internal
        if idyn is not None:
            md += [f"Internal dynamics (closed loop, m_e): {'**growing**' if idyn.growing else 'bounded'}; "
                   f"largest frozen-time Re λ = {idyn.max_real_eigenvalue_per_s:.3g} /s at t = "
                   f"{idyn.time_of_max_s:.3f} s, fastest internal mode {idyn.max_frequency_hz:.0f} Hz, "
                   f"amplitude growth (last/first quarter) {idyn.growth_ratio:.2f}.", ""]
        md += ["Figures: " + ", ".join(f"[{f}](figures/{name}/{f}.png)" for f in (
            "path", "torque_joint1", "torque_joint2", "flexural", "deviation", "coefficients", "compare_path",
            "compare_deviation", "compare_torque_joint1", "compare_torque_joint2")) + ".", ""]
        md += ["Readings of the paper's missing or garbled parameters (from the case file):", ""]
        md += [f"- {a}" for a in _assumptions(name)] + [""]
        md += ["Sensitivity (closed loop; each row one design, all else as in the case file):", "",
               "| field | value | status | C m_e [kg] | (1 + C) m_e [kg] | exact [kg] | binding (exact) |",
               "|---|---|---|---|---|---|---|"]
        for field, values, what in SENSITIVITY:
            stage(f"{name}: sensitivity to {field}")
            sweep = run_sweep(data, [(field, values)], fig_dir / f"sensitivity_{field.split('.')[-1]}.csv",
                              workers=workers)
            for row in sorted(sweep.rows, key=lambda rw: values.index(_typed(rw[field], values))):
                md.append(f"| {what} | {row[field]} | {row['status']} | {_fmt(row['dlcc_kg'])} | "
                          f"{_fmt(row['dlcc_additional_kg'])} | {_fmt(row['exact_dlcc_kg'])} | "
                          f"{row['exact_binding_constraint'] or '–'}"
                          f"{' joint ' + str(row['exact_binding_joint']) if row['exact_binding_joint'] else ''} |")
        md.append("")
        speeds = motor_speed_line(closed)
        md += [speeds, ""] if speeds else []
        if reading_search:
            stage(f"{name}: search of the paper's readings")
            search = search_readings(name, data, workers=workers)
            searches.append((search, data))
            md += readings_markdown(search)
        verdicts.append(claim_verdict(name, c, o))
        open_exact[name] = o["exact_dlcc_kg"]
        if controllers:
            from mujoco_sim.controller_study import controller_study

            stage(f"{name}: controllers, analytic and MuJoCo")
            controller_rows += controller_study(case, text)
    stage("controller payload mismatch")
    mismatch = _mismatch_section(cases, duration_override_s)
    md += ["## Does the paper's conclusion hold here?", "",
           "The paper: closed-loop control raises the DLCC when accuracy binds (case 3, +43 %) and leaves it "
           "unchanged when torque binds (case 2). In this reproduction (exact DLCC, closed loop over open loop):", ""]
    md += verdicts
    if searches:
        md += ["", "The same test under the reading nearest the paper, run closed and open loop on the figure that "
               "matched: a design of the reading search matched by a paper-method figure (the paper compares eq.-19 "
               "values), else one matched by its exact DLCC, else the design whose exact DLCC is nearest the "
               "published value with the published binding constraint:", ""]
        md += [_verdict_under_reading(search, case_data) for search, case_data in searches]
    md += ["", "A claim is counted as holding when, for a torque-bound case, the exact closed-loop DLCC is within "
           "±5 % of the open-loop one, and for an accuracy-bound case, more than 5 % above it.", "",
           *(_readings_summary([search for search, _ in searches]) if searches else []),
           *mismatch,
           *(_controllers_section(controller_rows, open_exact) if controllers else []),
           *_figure_index(out_dir, cases),
           *mujoco_section(controller_rows),
           f"_Wall time of this report: {time.perf_counter() - t0:.0f} s._", ""]
    path = out_dir / "reproduction.md"
    write_text_atomic(path, "\n".join(md))
    return path


#: The paper's closed-over-open DLCC ratio (sections 5-2 and 5-3; case 1 has no open-loop value).
PAPER_CLOSED_OVER_OPEN = {"case2": 1.0, "case3": 1.43}


#: Where each DLCC figure of the reading search sits in a compare() summary: (value key, binding key).
_SUMMARY_KEYS = {"dlcc_kg": ("dlcc_kg", "binding"), "dlcc_additional_kg": ("dlcc_additional_kg", "binding"),
                 "exact_dlcc_kg": ("exact_dlcc_kg", "exact_binding")}
_PAPER_METHOD = ("dlcc_kg", "dlcc_additional_kg")


def _reading_for_verdict(search: ReadingSearch) -> tuple[DesignOutcome, str] | None:
    """The design and DLCC figure to test the claim on: a design matched by a paper-method figure (the paper's
    closed/open comparison is between eq.-19 values), else one matched by its exact figure, else the design
    whose exact figure is nearest the paper's value with the paper's binding."""
    for keys in (_PAPER_METHOD, ("exact_dlcc_kg",)):
        for d in search.matched:
            k = next((k for k in keys if k in d.matches), None)
            if k is not None:
                return d, k
    d = search.closest("exact_dlcc_kg", same_binding=True)
    return None if d is None else (d, "exact_dlcc_kg")


def _verdict_under_reading(search: ReadingSearch, data: dict) -> str:
    """The paper's claim tested, closed vs open loop, on the design of the search nearest the paper."""
    pick = _reading_for_verdict(search)
    if pick is None:
        return f"- {search.case}: no design of the search has the paper's binding ({search.target.binding})."
    d, key = pick
    label = FIGURE_LABELS[key]
    where = (f"{search.describe(d)}; {'matched' if d.matches else 'no match'}, {label} "
             f"{_fmt(d.figures_kg[key])} kg against the paper's {search.target.dlcc_kg:g} kg")
    try:
        result, _, _ = compare(build_problem(parse_case(search.case_data(d, data), f"({search.case} reading)")))
    except DlccError as err:
        return f"- {search.case} ({where}): the comparison failed: {err}"
    value = _SUMMARY_KEYS[key][0]
    verdict = claim_verdict(search.case, result["closed_loop"], result["open_loop_result"], key)
    verdict = verdict.replace(f"- {search.case}: ", f"- {search.case} ({where}; {label}: closed "
                              f"{_fmt(result['closed_loop'][value])} kg, open "
                              f"{_fmt(result['open_loop_result'][value])} kg): ", 1)
    paper = PAPER_CLOSED_OVER_OPEN.get(search.case)
    return verdict + ("" if paper is None else f" The paper's closed/open: {paper:g}.")


def _readings_summary(searches: list[ReadingSearch]) -> list[str]:
    """One line per case: does any combination of readings give the published DLCC, and how close is the nearest."""
    md = ["## Can any reading give the published numbers?", "",
          "From the reading searches above (every combination of the paper's open readings; each search says which "
          f"designs ran the exact search; a match is within ±{MATCH_TOLERANCE:.0%} with the paper's binding "
          "constraint). The paper computed its values with eq. 19 (the paper method), so a match by the exact figure "
          "alone is a weaker one.", ""]
    for s in searches:
        tg = s.target
        if s.matched:
            by_paper = [d for d in s.matched if any(k in d.matches for k in _PAPER_METHOD)]
            line = (f"- {s.case}: **matched** by {len(s.matched)} of {len(s.designs)} designs: {len(by_paper)} by a "
                    f"paper-method figure (eq. 19, as the paper computed), {len(s.matched) - len(by_paper)} by the "
                    "exact figure only")
            if tg.instant:
                at = sum(1 for d in s.matched if any(d.instant_agrees(k, tg) for k in d.matches))
                line += f"; {at} of them bind at the paper's instant"
            for i, r in enumerate(s.readings):
                if r.paper_method_only and by_paper:
                    values = ", ".join(sorted({d.labels[i] for d in by_paper}))
                    line += f"; {r.what} of the paper-method matches: {values}"
            d = (by_paper or list(s.matched))[0]
            k = next(k for k in (*_PAPER_METHOD, "exact_dlcc_kg") if k in d.matches)
            exact = "" if k == "exact_dlcc_kg" else f"; its exact DLCC is {_fmt(d.figures_kg['exact_dlcc_kg'])} kg"
            md.append(line + f". For example {s.describe(d)}: {FIGURE_LABELS[k]} = "
                      f"{d.figures_kg[k]:.3g} kg ({d.figures_kg[k] / tg.dlcc_kg - 1.0:+.1%}, {d.bindings[k]}){exact}.")
            continue
        near = [(abs(d.figures_kg[k] / tg.dlcc_kg - 1.0), k, d) for k, _, _ in FIGURES
                if (d := s.closest(k, same_binding=True)) is not None]
        if not near:
            md.append(f"- {s.case}: no match; no design has the paper's binding ({tg.binding}) with a capacity.")
            continue
        _, k, d = min(near, key=lambda x: x[0])
        label = FIGURE_LABELS[k]
        md.append(f"- {s.case}: no match among {len(s.designs)} designs. Nearest with the paper's binding "
                  f"({tg.binding}): {label} = {d.figures_kg[k]:.3g} kg "
                  f"({d.figures_kg[k] / tg.dlcc_kg - 1.0:+.1%}) with {s.describe(d)}.")
    return md + [""]


def _figure_index(out_dir: Path, cases: tuple[str, ...]) -> list[str]:
    """Where each of the paper's figures 4–26 has its counterpart among the generated figures."""
    md = ["## The paper's figures and ours", "",
          f"Closed-loop figures of each case are in `{out_dir}/figures/<case>/`. The open-loop comparison "
          "overlays are `compare_*.png` in the same folder.", "",
          "| paper fig. | case | our figure | shows |", "|---|---|---|---|"]
    for fig, case, files, what in PAPER_FIGURES:
        if case in cases:
            md.append(f"| {fig} | {case} | " + ", ".join(f"`figures/{case}/{f.strip()}`" for f in files.split(","))
                      + f" | {what} |")
    return md + [""]


def mujoco_section(controller_rows: list) -> list[str]:
    """What the MuJoCo cross-check adds; the paper's controller on MuJoCo as this report's runs found it."""
    text = ("The closed-loop DLCC above is the arm with its joints exactly on θ_d: eq. 9 cancels the model's own "
            "dynamics exactly. An independent engine agrees with that *ideal* closed loop: MuJoCo with the joints "
            "servoed along θ_d (`dlcc validate CASE`, measured figures in [mujoco.md](mujoco.md)). ")
    fl = [r for r in controller_rows if r.controller == "feedback_linearization" and r.mujoco is not None]
    if fl:
        failed = [r for r in fl if r.mujoco["mujoco_status"] != "completed"]
        where = "; ".join(f"{r.case}: {r.mujoco['mujoco_message'] or r.mujoco['mujoco_status']}" for r in failed)
        text += (f"Run on the MuJoCo state, the paper's controller itself did not complete on {len(failed)} of "
                 f"{len(fl)} cases in this report's runs" + (f" ({where})" if failed else "") + ". ")
    text += ("Its joint feedback reaches the torque through the Schur inertia of the joints, which vanishes as the "
             "links are refined (`benchmarks/spillover.py` shows the same loss of stability on a finer analytic "
             "model), so the loop relies on an exact cancellation a real arm does not provide. A closed-loop DLCC "
             "from this method is that of an ideal joint-tracking controller, not a property of the controller the "
             "paper designs; the section \"Controllers that work on a real plant\" gives the capacity under "
             "controllers that do run on MuJoCo.")
    return ["## What the MuJoCo cross-check adds", "", text, ""]


def _controllers_section(rows: list, open_exact: dict) -> list[str]:
    """The DLCC under controllers that work on a plant other than their own model (docs/controllers.md)."""
    from mujoco_sim.controller_study import controller_markdown

    md = ["## Controllers that work on a real plant", "",
          "The paper's law cancels the joint dynamics through the full finite-element model at the measured "
          "state. The two other controllers feed the joints a torque known in advance and close only a collocated "
          "joint PD on each joint's encoder, which is passive and so stable on any plant: `joint_pd` with the rigid "
          "arm's inverse dynamics of the desired motion, `fe_feedforward_pd` with the torque with which the "
          "finite-element model itself follows θ_d (eq. 9 on its own model, computed offline) (`dlcc controllers`, "
          "[controllers.md](controllers.md)). Each case below is run under each controller at its default gains, "
          "analytic and on MuJoCo.", ""]
    md += controller_markdown(rows, open_loop_exact_kg=open_exact)
    for case in dict.fromkeys(r.case for r in rows):
        mine = {r.controller: r for r in rows if r.case == case}
        paper = mine.get("feedback_linearization")
        if paper is None or not paper.analytic_dlcc.exact_dlcc_kg:
            continue
        opened = open_exact.get(case)
        parts = []
        for name in ("joint_pd", "fe_feedforward_pd"):
            row = mine.get(name)
            if row is None or row.analytic_dlcc.exact_dlcc_kg is None:
                continue
            kg = row.analytic_dlcc.exact_dlcc_kg
            ratio = f" ({kg / opened:.2f}× the open loop's {opened:.3f} kg)" if opened else ""
            parts.append(f"{kg:.3f} kg under `{name}`{ratio}")
        if parts:
            md.append(f"- {case}: exact DLCC " + ", ".join(parts)
                      + f", against {paper.analytic_dlcc.exact_dlcc_kg:.3f} kg under the paper's law.")
    return md + [""]


def _mismatch_section(cases: tuple[str, ...], duration_override_s: float | None) -> list[str]:
    """The controller-payload-mismatch study of :mod:`dlcc.mismatch`, one table per case."""
    from dlcc.mismatch import ASSUMED_FRACTIONS, GAINS, mismatch_markdown, mismatch_study

    md = ["## Controller payload mismatch and the gains λ1, λ2", "",
          "The controller's model (eq. 9) assumes a payload; the arm carries the case's initial payload m_e. "
          f"Assumed / carried = {', '.join(f'{f:g}' for f in ASSUMED_FRACTIONS)}, gains (λ1, λ2) = "
          + ", ".join(f"({a:g}, {b:g})" for a, b in GAINS) + " (the paper's first; the others critically damped, "
          "λ1² = 4 λ2). With a matched model θ̈ = ν exactly and the gains only act on initial errors (joint error "
          "~1e-11 rad). With a mismatched one the residual of the cancellation drives the joints and only the gains "
          "pull them back. *Peak joint error* is max |θ − θ_d|; a run that *diverged* left the small-deflection "
          "range (its peak values are up to that time).", ""]
    for name in cases:
        case, _, data = _load(name, duration_override_s)
        rows = mismatch_study(data)
        bound = case.dlcc.accuracy_bound_m
        mismatched = [r for r in rows if abs(r.assumed_kg - r.carried_kg) > 1e-12]
        summary = []
        for lam in GAINS:
            mine = [r for r in mismatched if (r.lambda1, r.lambda2) == lam]
            ok = sum(r.status == "completed" and r.peak_deviation_m <= bound for r in mine)
            summary.append(f"(λ1, λ2) = ({lam[0]:g}, {lam[1]:g}): {ok} of {len(mine)} mismatched runs stay within "
                           f"the {bound * 1e3:g} mm accuracy bound")
        md += [f"### {name} (carrying {case.dlcc.initial_payload_kg:g} kg)", "", "; ".join(summary) + ".", "",
               *mismatch_markdown(rows, bound), ""]
    return md


def claim_verdict(name: str, closed: dict, opened: dict, key: str = "exact_dlcc_kg") -> str:
    """The paper's claim tested on one case from the computed numbers only: DLCC figure ``key`` (a reading-search
    figure key, default the exact DLCC) closed over open loop."""
    value, binding = _SUMMARY_KEYS[key]
    label = "exact DLCC" if key == "exact_dlcc_kg" else FIGURE_LABELS[key]
    b, kg_closed, kg_open = closed[binding], closed[value], opened[value]
    if key == "exact_dlcc_kg" and (closed.get("exact_status") == "not_bracketed"
                                   or opened.get("exact_status") == "not_bracketed"):
        return f"- {name}: not testable: an exact search was not bracketed (feasible up to the search limit)."
    if not isinstance(kg_closed, (int, float)) or kg_closed <= 0.0 or not b:
        return f"- {name}: not testable: the closed-loop {label} is {_fmt(kg_closed)} kg (status {closed['status']})."
    if not isinstance(kg_open, (int, float)):
        return f"- {name}: not testable: the open-loop {label} is {_fmt(kg_open)} (status {opened['status']})."
    if b["constraint"] == "torque":
        claim = "torque binds, so closed and open loop should agree"
    else:
        claim = "accuracy binds, so closed loop should carry more"
    if kg_open <= 0.0:
        holds = "holds only qualitatively" if b["constraint"] == "accuracy" else "does not hold"
        return f"- {name}: {claim}; the open loop has no capacity ({label} {_fmt(kg_open)} kg): the claim {holds}."
    ratio = float(kg_closed) / float(kg_open)
    holds = abs(ratio - 1.0) <= 0.05 if b["constraint"] == "torque" else ratio > 1.05
    return f"- {name}: {claim}; closed/open = {ratio:.3f}: the claim {'holds' if holds else 'does not hold'}."


def _typed(v: Any, values: list) -> Any:
    for x in values:
        if str(x) == str(v) or (isinstance(x, (int, float)) and _same(x, v)):
            return x
    return values[0]


def _same(x: float, v: Any) -> bool:
    try:
        return float(v) == float(x)
    except (TypeError, ValueError):
        return False
