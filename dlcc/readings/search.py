"""The full-factorial search over the readings: one DLCC study per design, compared with the paper."""

from __future__ import annotations

import copy
import itertools
import json
import multiprocessing as mp
import time
from collections.abc import Iterator
from contextlib import closing
from typing import Any

from dlcc.errors import DlccError
from dlcc.paper import PAPER_TARGETS, PaperTarget
from dlcc.parallel import process_map_unordered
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
from dlcc.shared_runs import SharedRuns
from dlcc.study import StudyStatus
from dlcc.sweep import design_threads, evaluate_design, motion_groups


def _all_of(rows: Iterator[tuple[int, Any]]) -> list[tuple[int, Any]]:
    """Every (index, result) of a run of designs, collected; on an interrupt the worker processes stop at once."""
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
    DlccError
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
            raise DlccError(f"{name}: the readings {_words(readings, combos[j])} and {_words(readings, combos[i])} "
                             "give the same case")
    first_is_case_file = _key(cases[0]) == _key(case_data)
    # Each combination at the first option of every paper-method-only reading (a primary) runs with the exact
    # search, then its other initial loads: paper method only where the primary has a capacity; with the exact
    # search where it failed (its initial-load run may have diverged); not run where the arm is infeasible without
    # load, which no initial load changes. A primary and its initial loads move alike under the paper's law and go
    # to one worker (with the primaries that move alike), where they share their runs (dlcc.shared_runs).
    pm = [k for k, r in enumerate(readings) if r.paper_method_only]
    primary_of = [combos.index(tuple(r.options[0] if k in pm else o for k, (r, o) in enumerate(
        zip(readings, combo, strict=True)))) for combo in combos]
    primaries = [i for i in range(len(combos)) if primary_of[i] == i]
    others = {i: [j for j in range(len(combos)) if primary_of[j] == i and j != i] for i in primaries}
    rows: dict[int, dict] = {}
    run: dict[int, str] = {}
    n = workers or mp.cpu_count()
    groups = [[primaries[k] for k in g] for g in motion_groups({}, [_whole(cases[i]) for i in primaries], n)]
    jobs = [([(i, _whole(cases[i]), [(j, _whole(cases[j])) for j in others[i]]) for i in g], design_threads(
        len(groups), n)) for g in groups]
    chains = _in_order(jobs) if n <= 1 else process_map_unordered(_chain, jobs, n)
    for _, chain in _all_of(chains):
        for i, row, how in chain:
            rows[i], run[i] = row, how
    for i in range(len(combos)):
        if i not in rows:  # infeasible without load at the first initial load: at every initial load
            primary = rows[primary_of[i]]
            rows[i] = {"status": primary["status"], "message": "as at the first initial load (no capacity "
                       "without load)", **{f: primary[f] for f in EXACT_FIELDS}}
            run[i] = "not run"
    designs = tuple(_outcome(rows[i], combo, cases[i], target, tolerance, run[i] == "exact", run[i])
                    for i, combo in enumerate(combos))
    status = "matched" if any(d.matches for d in designs) else "not_matched"
    return ReadingSearch(name, target, readings, designs, first_is_case_file, status, time.perf_counter() - t0)


def _chain(primaries: list[tuple[int, dict, list[tuple[int, dict]]]], threads: int) -> list[tuple[int, dict, str]]:
    """Rows of primaries and their other initial loads, in one worker with one :class:`dlcc.shared_runs.SharedRuns`.

    Each primary ``(index, design, [(index, design), ...])`` runs with the exact search, then each of its other
    initial loads as :func:`search_readings` says; returns ``(index, row, how it ran)`` for every design run.
    """
    shared = SharedRuns()
    out = []
    for i, design, dependents in primaries:
        primary = evaluate_design({}, design, True, shared, threads)
        out.append((i, primary, "exact"))
        for j, other in dependents:
            if primary["status"] in WITH_CAPACITY:
                row = evaluate_design({}, other, False, shared, threads)
                row.update({f: primary[f] for f in EXACT_FIELDS})
                out.append((j, row, "paper method"))
            elif primary["status"] == StudyStatus.FAILED:
                out.append((j, evaluate_design({}, other, True, shared, threads), "exact"))
    return out


def _in_order(jobs: list[tuple]) -> Iterator[tuple[int, list[tuple[int, dict, str]]]]:
    """The chains of ``jobs`` one after the other, in this process (one worker)."""
    for k, job in enumerate(jobs):
        yield k, _chain(*job)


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
