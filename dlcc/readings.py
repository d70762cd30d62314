"""Can any reading of the paper's garbled or missing parameters reproduce its published DLCC?

The paper leaves parameters out (durations, elbow branch, initial loads of cases 2–3, the path frame
of case 3) and prints some garbled (Tables 2 and 3 swap the names and the units of the motor rows,
give a "moment of inertia" in kg·m² where a second moment of area in m⁴ is needed, and call the link
masses "mass"). The case files take one reading of each and say so. This module takes *every*
plausible reading at once: a full-factorial grid of the readings in :data:`READINGS`, each design a
complete DLCC study (paper method and exact search), and asks whether any design gives the published
number with the published binding constraint.

A design *matches* when one of its three DLCC figures — eq. 19 as printed (C m_e), the reading
(1 + C) m_e, or the exact capacity — is within :data:`MATCH_TOLERANCE` of the paper's value and the
constraint that binds (torque, and the joint where the paper is unambiguous, or accuracy) for that
figure is the paper's. Whether the binding instant also agrees is reported beside it. The defaults of
the case files are never changed by this search.

The initial load m_e only enters the paper method (eqs. 12, 17, 19), not the definition of the exact
capacity, so a reading marked ``paper_method_only`` is run without the exact search on designs that
have a capacity at its first option (their exact figure is that design's: the search's seeds do include
the initial-load run, so where feasibility is not monotone in the payload another m_e could find another
boundary); it is run with the exact search where the first option failed, and not at all where the arm
is infeasible without load (which no m_e changes).
"""

from __future__ import annotations

import copy
import itertools
import json
import math
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import closing
from dataclasses import dataclass
from typing import Any

from dlcc.paper import PAPER_TARGETS, PaperTarget
from dlcc.sweep import execute_designs, set_field

#: Relative distance from the paper's value counted as a match. The paper prints its DLCCs to 2–3 digits
#: from its own one-element-per-link simulation. Our figures move by up to 3 % with the element count
#: (case 1, C m_e: 0.2747 kg at 1 element, 0.2833 kg at 2) and the exact DLCC agrees with MuJoCo within
#: 0.4 % at a converged rod resolution; 10 % is wider than those, so a miss is a difference in the model,
#: not in the numerics.
MATCH_TOLERANCE = 0.10


#: Study statuses that come with a capacity (the initial load may exceed it: the paper's case-2 value is
#: below the 0.5 kg initial load the case file assumes).
WITH_CAPACITY = ("ok", "infeasible_initial_load")

#: The three DLCC figures of a design: (row key, binding prefix, label).
FIGURES = (
    ("dlcc_kg", "", "C m_e (eq. 19 as printed)"),
    ("dlcc_additional_kg", "", "(1 + C) m_e"),
    ("exact_dlcc_kg", "exact_", "exact"),
)
FIGURE_LABELS = {key: label for key, _, label in FIGURES}
_EXACT_FIELDS = ("exact_dlcc_kg", "exact_status", "exact_binding_constraint", "exact_binding_joint",
                 "exact_binding_time_s")


@dataclass(frozen=True)
class Option:
    """One reading of one parameter: a label and the case-file fields it sets (``set_field`` paths).

    ``overrides`` is either a mapping or a function of the case dict returning one (for readings derived
    from the case's own values, such as swapping two rows of a table).
    """

    label: str
    overrides: Mapping[str, Any] | Callable[[dict], Mapping[str, Any]]

    def resolve(self, case_data: dict) -> dict[str, Any]:
        over = self.overrides(case_data) if callable(self.overrides) else self.overrides
        return copy.deepcopy(dict(over))


@dataclass(frozen=True)
class Reading:
    """A parameter the paper leaves open and its plausible readings (the case file's is normally first).

    ``paper_method_only``: the reading changes only the paper method's figures (the initial load).
    """

    what: str
    options: tuple[Option, ...]
    paper_method_only: bool = False


@dataclass(frozen=True)
class DesignOutcome:
    """One combination of readings and its DLCC study."""

    labels: tuple[str, ...]  # one per reading, in the order of the search's readings
    status: str
    message: str
    figures_kg: dict[str, float | None]  # FIGURES key -> value (exact: None unless the search found it)
    bindings: dict[str, str]  # FIGURES key -> "torque joint 2", "accuracy", "–"
    binding_times_s: dict[str, float | None]  # FIGURES key -> time of the binding instant
    duration_s: float
    matches: tuple[str, ...]  # FIGURES keys that match the paper
    own_exact: bool = True  # False: a paper-method-only variant whose exact figure is that of its first option
    run: str = "exact"  # "exact" (paper method and exact search), "paper method", "not run"

    def instant_agrees(self, key: str, target: PaperTarget) -> bool | None:
        """Whether the binding instant of figure ``key`` is where the paper says (None: the paper does not say)."""
        t = self.binding_times_s.get(key)
        if target.instant is None or t is None:
            return None
        lo, hi = target.instant
        return lo * self.duration_s <= t <= hi * self.duration_s


@dataclass(frozen=True)
class ReadingSearch:
    """Result of :func:`search_readings` for one case."""

    case: str
    target: PaperTarget
    readings: tuple[Reading, ...]
    designs: tuple[DesignOutcome, ...]
    first_is_case_file: bool  # the first options together reproduce the case file
    status: str  # "matched" | "not_matched"
    wall_time_s: float

    @property
    def matched(self) -> tuple[DesignOutcome, ...]:
        return tuple(d for d in self.designs if d.matches)

    def describe(self, design: DesignOutcome) -> str:
        """The readings of ``design`` in words: "elbow branch: down; ..."."""
        return "; ".join(f"{r.what}: {lab}" for r, lab in zip(self.readings, design.labels, strict=True))

    def case_data(self, design: DesignOutcome, base_case: dict) -> dict:
        """The case dict of ``design``: ``base_case`` (the dict the search ran on) with its readings applied."""
        options = [next(o for o in r.options if o.label == lab)
                   for r, lab in zip(self.readings, design.labels, strict=True)]
        return _apply(base_case, options)

    def closest(self, key: str, same_binding: bool = False) -> DesignOutcome | None:
        """The design whose figure ``key`` is nearest the paper's value (optionally with its binding)."""
        pool = [d for d in self.designs if d.status in WITH_CAPACITY and _positive(d.figures_kg.get(key))
                and (d.own_exact or key != "exact_dlcc_kg")
                and (not same_binding or _same_binding(d.bindings[key], self.target))]
        return min(pool, key=lambda d: abs(d.figures_kg[key] / self.target.dlcc_kg - 1.0), default=None)


# ----------------------------------------------------------------------------- the readings
def _swap_motor_rows(data: dict) -> dict[str, Any]:
    """Trust the units of Tables 2–3 instead of the row names: the "spring constant" row [N·m] is k1
    and the "stall torque" row [N·m·s/rad] is k2, i.e. the case file's k1 and k2 swapped."""
    out: dict[str, Any] = {}
    for i, link in enumerate(data["links"]):
        out[f"links.{i}.motor.stall_torque_nm"] = float(link["motor"]["speed_coefficient_nm_s_rad"])
        out[f"links.{i}.motor.speed_coefficient_nm_s_rad"] = float(link["motor"]["stall_torque_nm"])
    return out


def _masses_per_length(data: dict) -> dict[str, Any]:
    """Read the tables' "mass" m_i as a mass per length [kg/m] (Table 1's quantity) instead of the whole
    link's mass."""
    return {f"links.{i}.mass_per_length_kg_m": float(f"{lk['mass_per_length_kg_m'] * lk['length_m']:.4g}")
            for i, lk in enumerate(data["links"])}


def _base_and_frame(base_x: list[float], circle_on_base: bool, duration_s: float) -> Callable[[dict], dict]:
    """Base path x_b(t) (polynomial, ascending powers), the frame of the circle, and the duration."""

    def overrides(data: dict) -> dict[str, Any]:
        base = {"type": "components", "x": {"type": "polynomial", "coefficients": list(base_x)}, "y": 0.0}
        out: dict[str, Any] = {"path.base": base, "path.duration_s": duration_s}
        if circle_on_base:  # the circle is described relative to the moving base: desired path = circle + base
            out["path.end_effector"] = {"type": "sum", "terms": [copy.deepcopy(data["path"]["end_effector"]), base]}
        return out

    return overrides


def _case3_motions() -> tuple[Option, ...]:
    """"The base moves horizontally with a velocity of V_b = 0.5 t" (x_b = 0.25 t², the case file's) or at
    0.5 m/s (x_b = 0.5 t), and the circle fixed in the plane or carried by the base. A fixed circle is
    out of reach once the base has moved on (from about 3.6 s for x_b = 0.25 t²), so longer motions are
    only searched with the circle on the base."""
    out = []
    for base_x, base_text in (([0.0, 0.0, 0.25], "x_b = 0.25 t²"), ([0.0, 0.5], "x_b = 0.5 t")):
        for t in (2.0, 3.0):
            out.append(Option(f"{base_text}, circle fixed, T = {t:g} s", _base_and_frame(base_x, False, t)))
        for t in (2.0, 4.0, 6.0, 7.0, 8.0, 10.0):
            out.append(Option(f"{base_text}, circle on the base, T = {t:g} s", _base_and_frame(base_x, True, t)))
    return tuple(out)


def _elbow() -> Reading:
    return Reading("elbow branch", (Option("up", {"path.elbow": "up"}), Option("down", {"path.elbow": "down"})))


def _initial_load(values_kg: tuple[float, ...]) -> Reading:
    return Reading("initial load m_e", tuple(Option(f"{m:g} kg", {"dlcc.initial_payload_kg": m}) for m in values_kg),
                   paper_method_only=True)


_MOTOR_ROWS = Reading("motor rows of the table", (Option("by row name", {}), Option("by unit", _swap_motor_rows)))
_MASSES = Reading("table 'mass'", (Option("whole link", {}), Option("per metre", _masses_per_length)))
_SECOND_MOMENT = (Option("I = 5.5e-8 m⁴ (Table 1)", {"links.*.area_moment_m4": 5.5e-8}),
                  Option("I = 5.5e-9 m⁴", {"links.*.area_moment_m4": 5.5e-9}),
                  Option("I = 5.5e-10 m⁴", {"links.*.area_moment_m4": 5.5e-10}))
_INERTIA_TEXT = "'moment of inertia 5.5e-4 kg·m²'"

#: The readings searched per case; each first option is the case file's own reading.
READINGS: dict[str, tuple[Reading, ...]] = {
    "case1": (
        _elbow(),
        # Eq. 1 has no damping; the issue asks for 0–10 %. 15 and 20 % show how far the trend must go.
        Reading("structural damping ratio", tuple(Option(f"ζ = {z:g}", {"links.*.damping_ratio": z})
                                                  for z in (0.0, 0.02, 0.05, 0.10, 0.15, 0.20))),
    ),
    "case2": (
        _MOTOR_ROWS, _MASSES,
        Reading(_INERTIA_TEXT, (*_SECOND_MOMENT, Option("hub 5.5e-4 kg·m², I of Table 1", {
            "links.*.area_moment_m4": 5.5e-8, "links.*.hub_inertia_kg_m2": 5.5e-4}))),
        _elbow(),
        _initial_load((0.5, 0.25, 0.1, 0.02)),
    ),
    # The hub reading of case 2 changes its DLCC by < 0.1 %, so case 3 does not repeat it.
    "case3": (
        _MOTOR_ROWS, _MASSES, Reading(_INERTIA_TEXT, _SECOND_MOMENT),
        Reading("base motion, path frame, duration", _case3_motions()),
        _elbow(),
        _initial_load((0.5, 0.25, 0.1)),
    ),
}


# ----------------------------------------------------------------------------- the search
def _all_of(rows: Iterator[tuple[int, dict]]) -> list[tuple[int, dict]]:
    """Every (index, row) of a design run, collected; on an interrupt the worker processes stop at once."""
    with closing(rows) as finished:
        return list(finished)


def search_readings(name: str, case_data: dict, readings: tuple[Reading, ...] | None = None,
                    target: PaperTarget | None = None, workers: int | None = None,
                    tolerance: float = MATCH_TOLERANCE) -> ReadingSearch:
    """Run the DLCC study of every combination of readings and compare each with the paper.

    Parameters
    ----------
    name : str
        Case name (selects :data:`READINGS` and :data:`PAPER_TARGETS` unless given).
    case_data : dict
        The case as read from TOML (the readings are applied on top of it).
    readings : tuple of Reading, optional
    target : PaperTarget, optional
    workers : int, optional
        Local worker processes (default: CPU count).
    tolerance : float
        Relative distance from the paper's value that counts as a match.

    Raises
    ------
    ValueError
        When two combinations of readings give the same case (the readings overlap).
    """
    t0 = time.perf_counter()
    readings = READINGS[name] if readings is None else readings
    target = PAPER_TARGETS[name] if target is None else target
    combos = list(itertools.product(*(r.options for r in readings)))
    cases = [_apply(case_data, combo) for combo in combos]
    seen: dict[str, int] = {}
    for i, data in enumerate(cases):
        j = seen.setdefault(_key(data), i)
        if j != i:
            raise ValueError(f"{name}: the readings {_words(readings, combos[j])} and {_words(readings, combos[i])} "
                             "give the same case")
    first_is_case_file = _key(cases[0]) == _key(case_data)
    # Stage 1: the combinations at the first option of every paper-method-only reading, with the exact search.
    pm = [k for k, r in enumerate(readings) if r.paper_method_only]
    primary_of = [combos.index(tuple(r.options[0] if k in pm else o for k, (r, o) in enumerate(
        zip(readings, combo, strict=True)))) for combo in combos]
    stage1 = [i for i in range(len(combos)) if primary_of[i] == i]
    rows: dict[int, dict] = {}
    for k, row in _all_of(execute_designs({}, [_whole(cases[i]) for i in stage1], exact=True, workers=workers)):
        rows[stage1[k]] = row
    # Stage 2: the other initial loads. Paper method only where the primary has a capacity; with the exact
    # search where it failed (its initial-load run may have diverged); not run where the arm is infeasible
    # without load, which no initial load changes.
    others = [i for i in range(len(combos)) if primary_of[i] != i]
    paper_only = [i for i in others if rows[primary_of[i]]["status"] in WITH_CAPACITY]
    rerun = [i for i in others if rows[primary_of[i]]["status"] == "failed"]
    for k, row in _all_of(execute_designs({}, [_whole(cases[i]) for i in paper_only], exact=False, workers=workers)):
        primary = rows[primary_of[paper_only[k]]]
        row.update({f: primary[f] for f in _EXACT_FIELDS})
        rows[paper_only[k]] = row
    for k, row in _all_of(execute_designs({}, [_whole(cases[i]) for i in rerun], exact=True, workers=workers)):
        rows[rerun[k]] = row
    run = {i: "exact" for i in stage1 + rerun} | {i: "paper method" for i in paper_only}
    for i in others:
        if i not in rows:  # infeasible without load at the first initial load: at every initial load
            primary = rows[primary_of[i]]
            rows[i] = {"status": primary["status"], "message": "as at the first initial load (no capacity "
                       "without load)", **{f: primary[f] for f in _EXACT_FIELDS}}
            run[i] = "not run"
    designs = tuple(_outcome(rows[i], combo, cases[i], target, tolerance, primary_of[i] == i or i in rerun, run[i])
                    for i, combo in enumerate(combos))
    status = "matched" if any(d.matches for d in designs) else "not_matched"
    return ReadingSearch(name, target, readings, designs, first_is_case_file, status, time.perf_counter() - t0)


def _apply(base_case: dict, options: tuple[Option, ...] | list[Option]) -> dict:
    data = copy.deepcopy(base_case)
    for option in options:
        for path, value in option.resolve(base_case).items():
            set_field(data, path, value)
    return data


def _whole(data: dict) -> dict[str, Any]:
    """A design that replaces the whole case (``evaluate_design`` applied to an empty base)."""
    return {key: copy.deepcopy(value) for key, value in data.items()}


def _key(data: dict) -> str:
    """Canonical form of a case: the parsed case with its defaults filled in (the raw dict if it does not parse)."""
    from dlcc.case import parse_case
    from dlcc.errors import CaseFileError

    try:
        data = parse_case(data).model_dump(mode="json")
    except CaseFileError:
        pass
    return json.dumps(data, sort_keys=True, default=str)


def _words(readings: tuple[Reading, ...], combo: tuple[Option, ...]) -> str:
    return "(" + "; ".join(f"{r.what}: {o.label}" for r, o in zip(readings, combo, strict=True)) + ")"


def _positive(v: Any) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0


def _same_binding(found: str, target: PaperTarget) -> bool:
    """A target without a joint accepts the constraint at any joint."""
    return found == target.binding or (target.joint is None and found.split(" joint ")[0] == target.constraint)


def _outcome(row: dict, combo: tuple[Option, ...], data: dict, target: PaperTarget,
             tolerance: float, own_exact: bool, run: str) -> DesignOutcome:
    """One design's figures and matches; a non-primary design's exact figure is its primary's and is not
    counted as its own match (it would count the same arm once per initial load)."""
    figures, bindings, times, matches = {}, {}, {}, []
    for key, prefix, _ in FIGURES:
        value = row.get(key)
        figures[key] = float(value) if isinstance(value, (int, float)) else None
        if key == "exact_dlcc_kg" and row.get("exact_status") not in ("found", "infeasible_without_load"):
            figures[key] = None  # not bracketed: a lower bound, not a capacity
        c, j = row.get(prefix + "binding_constraint"), row.get(prefix + "binding_joint")
        bindings[key] = (c + (f" joint {j}" if j else "")) if c else "–"
        t = row.get(prefix + "binding_time_s")
        times[key] = float(t) if isinstance(t, (int, float)) else None
        if (row["status"] in WITH_CAPACITY and _positive(figures[key]) and (own_exact or key != "exact_dlcc_kg")
                and abs(figures[key] / target.dlcc_kg - 1.0) <= tolerance and _same_binding(bindings[key], target)):
            matches.append(key)
    return DesignOutcome(tuple(o.label for o in combo), str(row["status"]), str(row.get("message") or ""),
                         figures, bindings, times, float(data["path"]["duration_s"]), tuple(matches), own_exact, run)
# ----------------------------------------------------------------------------- the report section
def motor_speed_line(study: Any) -> str:
    """Peak joint rates of the no-load run against the motors' no-load speeds ω_nl = k1 / k2 (eq. 14).

    A joint that must turn faster than ω_nl has U⁺ < 0 (or U⁻ > 0) there: no torque of the needed sign
    is available, whatever the payload.
    """
    import numpy as np

    run = study.runs["no_load"]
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
        vals = [d.figures_kg[key] for d in capable if _positive(d.figures_kg[key])]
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
        status = d.status if d.status != "failed" else "failed: " + d.message[:70]
        md.append("| " + " | ".join(d.labels) + f" | {status} | {_figures(d)} | {d.bindings['dlcc_kg']} | "
                  f"{d.bindings['exact_dlcc_kg']} |")
    md += ["", "</details>", "", f"_Search wall time: {search.wall_time_s:.0f} s._", ""]
    return md


def _instant(d: DesignOutcome, key: str, target: PaperTarget) -> str:
    """Whether the binding instant is the paper's; said only when the binding constraint is."""
    if not _same_binding(d.bindings[key], target):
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
            status = d.status if d.status != "failed" else "failed: " + d.message[:70]
            md.append(f"| {r.what} | {opt.label} | {status} | {_figures(d)} | {d.bindings['exact_dlcc_kg']} |")
    return md + [""]


def _figures(d: DesignOutcome) -> str:
    return " | ".join(_num(d.figures_kg[k]) for k, _, _ in FIGURES)


def _num(v: float | None) -> str:
    return "–" if v is None or not math.isfinite(v) else f"{v:.4g}"
