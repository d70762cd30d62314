"""The full-factorial search over the readings: one DLCC study per design, compared with the paper."""

from __future__ import annotations

import copy
import itertools
import json
import time
from collections.abc import Iterator
from contextlib import closing
from typing import Any

from dlcc.paper import PAPER_TARGETS, PaperTarget
from dlcc.readings.catalogue import READINGS
from dlcc.readings.outcomes import (
    EXACT_FIELDS,
    FIGURES,
    MATCH_TOLERANCE,
    WITH_CAPACITY,
    DesignOutcome,
    Option,
    Reading,
    ReadingSearch,
    apply_options,
    binding_matches,
    positive,
)
from dlcc.sweep import execute_designs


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
    cases = [apply_options(case_data, combo) for combo in combos]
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
        row.update({f: primary[f] for f in EXACT_FIELDS})
        rows[paper_only[k]] = row
    for k, row in _all_of(execute_designs({}, [_whole(cases[i]) for i in rerun], exact=True, workers=workers)):
        rows[rerun[k]] = row
    run = {i: "exact" for i in stage1 + rerun} | {i: "paper method" for i in paper_only}
    for i in others:
        if i not in rows:  # infeasible without load at the first initial load: at every initial load
            primary = rows[primary_of[i]]
            rows[i] = {"status": primary["status"], "message": "as at the first initial load (no capacity "
                       "without load)", **{f: primary[f] for f in EXACT_FIELDS}}
            run[i] = "not run"
    designs = tuple(_outcome(rows[i], combo, cases[i], target, tolerance, primary_of[i] == i or i in rerun, run[i])
                    for i, combo in enumerate(combos))
    status = "matched" if any(d.matches for d in designs) else "not_matched"
    return ReadingSearch(name, target, readings, designs, first_is_case_file, status, time.perf_counter() - t0)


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
        if (row["status"] in WITH_CAPACITY and positive(figures[key]) and (own_exact or key != "exact_dlcc_kg")
                and abs(figures[key] / target.dlcc_kg - 1.0) <= tolerance and binding_matches(bindings[key], target)):
            matches.append(key)
    return DesignOutcome(tuple(o.label for o in combo), str(row["status"]), str(row.get("message") or ""),
                         figures, bindings, times, float(data["path"]["duration_s"]), tuple(matches), own_exact, run)
