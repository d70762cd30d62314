"""Can any reading of the paper's garbled or missing parameters reproduce its published DLCC?

The paper leaves parameters out (durations, elbow branch, damping, initial loads) and prints some
garbled (Tables 2 and 3 swap the names and the units of the motor rows, give a "moment of inertia" in
kg·m² where a second moment of area in m⁴ is needed, and call the link masses "mass"). The case
files take one reading of each and say so. This module takes *every* plausible reading at once: a
full-factorial grid of the readings listed in :data:`READINGS`, each design a complete DLCC study
(paper method and exact search), and asks whether any design gives the published number with the
published binding constraint.

A design *matches* when one of its three DLCC figures — eq. 19 as printed (C m_e), the reading
(1 + C) m_e, or the exact capacity — is within :data:`MATCH_TOLERANCE` of the paper's value and the
constraint that binds (torque and joint, or accuracy) for that figure is the paper's. The defaults of
the case files are never changed by this search.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from dlcc.report import PAPER_DLCC_KG
from dlcc.sweep import execute_designs

#: Relative distance from the paper's value counted as a match. The paper prints its DLCCs to 2–3
#: digits and reads them off its own simulation with one element per link; 10 % is wider than any
#: numerical difference we measured between element counts (< 1 %) or engines (MuJoCo, < 0.5 %), so
#: a miss is a difference in the model, not in the numerics.
MATCH_TOLERANCE = 0.10

#: What the paper reports for the closed loop: DLCC [kg], binding constraint, binding joint (None = not said).
PAPER_TARGETS: dict[str, tuple[float, str, int | None]] = {
    name: (PAPER_DLCC_KG[name], constraint, joint)
    for name, constraint, joint in (("case1", "torque", 1), ("case2", "torque", 2), ("case3", "accuracy", None))
}

#: Study statuses that come with a capacity (the initial load may exceed it: the paper's case-2 value is
#: below the 0.5 kg initial load we assume).
WITH_CAPACITY = ("ok", "infeasible_initial_load")

#: The three DLCC figures of a design: (row key, binding prefix, label).
FIGURES = (
    ("dlcc_kg", "", "C m_e (eq. 19 as printed)"),
    ("dlcc_additional_kg", "", "(1 + C) m_e"),
    ("exact_dlcc_kg", "exact_", "exact"),
)


@dataclass(frozen=True)
class Option:
    """One reading of one parameter: a label and the case-file fields it sets (``set_field`` paths).

    ``overrides`` is either a mapping or a function of the case dict returning one (for readings that are
    derived from the case's own values, such as swapping two rows of a table).
    """

    label: str
    overrides: Mapping[str, Any] | Callable[[dict], Mapping[str, Any]]

    def resolve(self, case_data: dict) -> dict[str, Any]:
        over = self.overrides(case_data) if callable(self.overrides) else self.overrides
        return dict(over)


@dataclass(frozen=True)
class Reading:
    """A parameter the paper leaves open, and its plausible readings (the first is the case file's)."""

    what: str
    options: tuple[Option, ...]


@dataclass(frozen=True)
class DesignOutcome:
    """One combination of readings and its DLCC study."""

    labels: tuple[str, ...]  # one per reading, in the order of the search's readings
    status: str
    message: str
    figures_kg: dict[str, float | None]  # FIGURES key -> value
    bindings: dict[str, str]  # FIGURES key -> "torque joint 2", "accuracy", "–"
    binding_times_s: dict[str, float | None]  # FIGURES key -> time of the binding instant
    matches: tuple[str, ...]  # FIGURES keys that match the paper


@dataclass(frozen=True)
class ReadingSearch:
    """Result of :func:`search_readings` for one case."""

    case: str
    target_kg: float
    target_binding: str
    readings: tuple[Reading, ...]
    designs: tuple[DesignOutcome, ...]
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
        from dlcc.sweep import set_field

        data = copy.deepcopy(base_case)
        for reading, label in zip(self.readings, design.labels, strict=True):
            option = next(o for o in reading.options if o.label == label)
            for path, value in option.resolve(base_case).items():
                set_field(data, path, copy.deepcopy(value))
        return data

    def closest(self, key: str, same_binding: bool = False) -> DesignOutcome | None:
        """The design whose figure ``key`` is nearest the paper's value (optionally with its binding)."""
        pool = [d for d in self.designs if d.status in WITH_CAPACITY and _finite(d.figures_kg.get(key))
                and (not same_binding or _same_binding(d.bindings[key], self.target_binding))]
        return min(pool, key=lambda d: abs(math.log(max(d.figures_kg[key], 1e-9) / self.target_kg)), default=None)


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
    """Read the tables' "mass" m_i as a mass per length [kg/m] instead of the whole link's mass."""
    return {f"links.{i}.mass_per_length_kg_m": float(f"{lk['mass_per_length_kg_m'] * lk['length_m']:.4g}")
            for i, lk in enumerate(data["links"])}


def _circle_in_base_frame(data: dict) -> dict[str, Any]:
    """The circle is described relative to the moving base: the desired path is circle + base path."""
    return {"path.end_effector": {"type": "sum", "terms": [copy.deepcopy(data["path"]["end_effector"]),
                                                           copy.deepcopy(data["path"]["base"])]}}


_ELBOW = Reading("elbow branch", (Option("up", {}), Option("down", {"path.elbow": "down"})))
_MOTOR_ROWS = Reading("motor rows of the table", (Option("by row name", {}), Option("by unit", _swap_motor_rows)))
_MASSES = Reading("table 'mass'", (Option("whole link", {}), Option("per metre", _masses_per_length)))
_INERTIA = Reading("'moment of inertia 5.5e-4 kg·m²'", (
    Option("I = 5.5e-8 m⁴ (Table 1)", {}),
    Option("I = 5.5e-9 m⁴", {"links.*.area_moment_m4": 5.5e-9}),
    Option("I = 5.5e-10 m⁴", {"links.*.area_moment_m4": 5.5e-10}),
    Option("hub 5.5e-4 kg·m², I of Table 1", {"links.*.hub_inertia_kg_m2": 5.5e-4}),
))

#: The readings searched per case; each first option is the case file's own reading.
READINGS: dict[str, tuple[Reading, ...]] = {
    "case1": (
        _ELBOW,
        Reading("structural damping ratio", tuple(Option(f"ζ = {z:g}", {"links.*.damping_ratio": z} if z else {})
                                                  for z in (0.0, 0.02, 0.05, 0.10))),
    ),
    "case2": (_MOTOR_ROWS, _MASSES, _INERTIA, _ELBOW),
    "case3": (
        _MOTOR_ROWS,
        _INERTIA,
        Reading("base motion and path frame", (
            Option("x_b = 0.25 t², circle fixed", {}),
            Option("x_b = 0.5 t, circle fixed", {"path.base.x": {"type": "polynomial", "coefficients": [0.0, 0.5]}}),
            Option("x_b = 0.25 t², circle on the base", _circle_in_base_frame),
        )),
        Reading("duration", tuple(Option(f"T = {t:g} s", {"path.duration_s": t} if t != 2.0 else {})
                                  for t in (2.0, 3.0, 4.0, 6.0, 7.0, 8.0))),
        _ELBOW,
    ),
}


# ----------------------------------------------------------------------------- the search
def search_readings(name: str, case_data: dict, readings: tuple[Reading, ...] | None = None,
                    target: tuple[float, str, int | None] | None = None, workers: int | None = None,
                    tolerance: float = MATCH_TOLERANCE) -> ReadingSearch:
    """Run the DLCC study of every combination of readings and compare each with the paper.

    Parameters
    ----------
    name : str
        Case name (selects :data:`READINGS` and :data:`PAPER_TARGETS` unless given).
    case_data : dict
        The case as read from TOML (the readings are applied on top of it).
    readings : tuple of Reading, optional
    target : (kg, constraint, joint or None), optional
    workers : int, optional
        Local worker processes (default: CPU count).
    tolerance : float
        Relative distance from the paper's value that counts as a match.
    """
    t0 = time.perf_counter()
    readings = READINGS[name] if readings is None else readings
    target_kg, constraint, joint = PAPER_TARGETS[name] if target is None else target
    target_binding = constraint + (f" joint {joint}" if joint else "")
    combos = list(itertools.product(*(r.options for r in readings)))
    designs = []
    for combo in combos:
        over: dict[str, Any] = {}
        for opt in combo:
            over.update(opt.resolve(case_data))
        designs.append(over)
    by_key = {_key(d): combo for d, combo in zip(designs, combos, strict=True)}
    if len(by_key) != len(designs):
        raise ValueError(f"{name}: two combinations of readings give the same case; the readings overlap")
    outcomes = {}
    for row in execute_designs(case_data, designs, exact=True, workers=workers):
        combo = by_key[_key({k: row[k] for k in _override_keys(row)})]
        outcomes[tuple(o.label for o in combo)] = _outcome(row, combo, target_kg, target_binding, tolerance)
    ordered = tuple(outcomes[tuple(o.label for o in combo)] for combo in combos)
    status = "matched" if any(d.matches for d in ordered) else "not_matched"
    return ReadingSearch(name, target_kg, target_binding, readings, ordered, status, time.perf_counter() - t0)


def _override_keys(row: dict) -> list[str]:
    from dlcc.sweep import RESULT_COLUMNS

    return [k for k in row if k not in RESULT_COLUMNS]


def _key(overrides: dict[str, Any]) -> str:
    return json.dumps(overrides, sort_keys=True, default=str)


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0


def _same_binding(found: str, wanted: str) -> bool:
    """``wanted`` "torque" accepts any joint; "torque joint 2" only joint 2."""
    return found == wanted or (" joint " not in wanted and found.split(" joint ")[0] == wanted)


def _outcome(row: dict, combo: tuple[Option, ...], target_kg: float, target_binding: str,
             tolerance: float) -> DesignOutcome:
    figures, bindings, times, matches = {}, {}, {}, []
    for key, prefix, _ in FIGURES:
        value = row.get(key)
        figures[key] = float(value) if isinstance(value, (int, float)) else None
        c, j = row.get(prefix + "binding_constraint"), row.get(prefix + "binding_joint")
        bindings[key] = (c + (f" joint {j}" if j else "")) if c else "–"
        t = row.get(prefix + "binding_time_s")
        times[key] = float(t) if isinstance(t, (int, float)) else None
        if (row["status"] in WITH_CAPACITY and _finite(figures[key])
                and abs(figures[key] / target_kg - 1.0) <= tolerance and _same_binding(bindings[key], target_binding)):
            matches.append(key)
    return DesignOutcome(tuple(o.label for o in combo), str(row["status"]), str(row.get("message") or ""),
                         figures, bindings, times, tuple(matches))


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
    n = len(search.designs)
    capable = [d for d in search.designs if d.status in WITH_CAPACITY]
    md = [f"**Can any reading reproduce the paper's {search.target_kg:g} kg ({search.target_binding})?** "
          f"Every combination of these readings was run, {n} designs (first option = the case file's; "
          "a match is within "
          f"±{MATCH_TOLERANCE:.0%} of the paper's value with the paper's binding constraint):", ""]
    md += [f"- {r.what}: " + " / ".join(o.label for o in r.options) for r in search.readings] + [""]
    counts: dict[str, int] = {}
    for d in search.designs:
        counts[d.status] = counts.get(d.status, 0) + 1
    line = "Outcomes: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + "."
    for key, _, label in FIGURES:
        vals = [d.figures_kg[key] for d in capable if _finite(d.figures_kg[key])]
        if vals:
            line += f" {label}: {min(vals):.3g} – {max(vals):.3g} kg."
    md += [line, ""]
    if search.matched:
        md += [f"**Matched** by {len(search.matched)} of {n} designs" + (" (first 8):" if len(search.matched) > 8
                                                                       else ":"), ""]
        for d in search.matched[:8]:
            figs = ", ".join(f"{lab} = {d.figures_kg[k]:.3g} kg ({d.bindings[k]})"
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
            md.append(f"| {label}{' (paper binding)' if same else ''} | {v:.3g} | {v / search.target_kg - 1:+.1%} | "
                      f"{d.bindings[key]} | {'–' if t is None else f'{t:.3g}'} | {search.describe(d)} |")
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


def _effect_table(search: ReadingSearch) -> list[str]:
    """Each reading changed alone, all others as in the case file (read off the full grid, no extra runs)."""
    by_labels = {d.labels: d for d in search.designs}
    base_labels = tuple(r.options[0].label for r in search.readings)
    base = by_labels[base_labels]
    md = ["Effect of each reading alone (all others as in the case file):", "",
          "| reading | option | status | C m_e [kg] | (1 + C) m_e [kg] | exact [kg] | binding (exact) |",
          "|---|---|---|---|---|---|---|",
          f"| (the case file) | | {base.status} | " + _figures(base)
          + f" | {base.bindings['exact_dlcc_kg']} |"]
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
