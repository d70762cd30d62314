"""One DLCC study of a case: the paper's procedure end to end, plus the exact search.

:func:`run_study` is the path from a problem to a DLCC number: no-load run,
initially loaded run, load coefficients (eqs. 11–19), verification runs at
both readings of eq. 19, and the exact capacity. Figures and files are written
elsewhere (:mod:`dlcc.report`, :mod:`dlcc.plots`) from the returned result.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum

from dlcc.capacity import ExactCapacity, SearchStatus, Verification, exact_capacity, verify
from dlcc.case import Case
from dlcc.coefficients import LoadCoefficients, load_coefficients
from dlcc.internal import InternalDynamics, internal_dynamics
from dlcc.internal import applies_to as internal_applies_to
from dlcc.parallel import thread_map
from dlcc.problem import Problem
from dlcc.simulation import SimulationResult, simulate, simulate_batch


class StudyStatus(StrEnum):
    """Outcome of a study (a ``str``: compares equal to, and serializes as, its value)."""

    OK = "ok"
    #: C < 0: the initial load already violates a constraint.
    INFEASIBLE_INITIAL_LOAD = "infeasible_initial_load"
    #: Even the unloaded arm violates a constraint (its no-load run; with or without the exact search).
    INFEASIBLE_WITHOUT_LOAD = "infeasible_without_load"
    #: Read back from a run log that has no summary of the study (it failed or was cut short).
    UNKNOWN = "unknown"
    #: The study could not run (a sweep's design whose path is unreachable, or whose no-load run diverged): a
    #: sweep's row holds the message.
    FAILED = "failed"


def has_paper_method_capacity(status: str) -> bool:
    """Whether a study of ``status`` (a :class:`StudyStatus` or its value, as a sweep table holds it) has a
    paper-method DLCC: not where the arm is infeasible without load, where eq. 19's value is negative (case 3:
    C m_e = −4284 kg) and no capacity. The summaries, the report's tables and the sweep's figures show none there;
    ``result.json`` and ``sweep.csv`` keep the value."""
    return status != StudyStatus.INFEASIBLE_WITHOUT_LOAD


class RunLabel(StrEnum):
    """Names of a study's runs (keys of ``StudyResult.runs``, topics of the run log)."""

    NO_LOAD = "no_load"
    INITIAL_LOAD = "initial_load"
    PAPER_DLCC = "paper_dlcc"
    PAPER_DLCC_ADDITIONAL = "paper_dlcc_additional"
    EXACT_DLCC = "exact_dlcc"


#: Prefix of the exact search's runs: ``exact_search_1``, ``exact_search_2``, ...
EXACT_SEARCH_PREFIX = "exact_search_"


@dataclass(frozen=True)
class StudyResult:
    """Everything one ``dlcc run`` computes.

    Attributes
    ----------
    status : StudyStatus
    runs : dict of str to SimulationResult
        ``no_load``, ``initial_load``, ``paper_dlcc`` (eq. 19 as printed),
        ``paper_dlcc_additional`` (not in every study run without ``checks``) and, with the exact search,
        ``exact_dlcc``.
    coefficients : LoadCoefficients or None
        (None only in a study read back from a truncated log.)
    verification : Verification or None
        At the eq.-19-as-printed payload (the paper's section 5-1 check); None in a study read back
        from its run log (:func:`dlcc.log.replay.replot`), which keeps runs and coefficients only, and where
        :func:`run_study` ran without ``checks`` and without these runs.
    verification_additional : Verification or None
        At the (1 + C) m_e payload (None as above).
    exact : ExactCapacity or None
    timing_s : dict of str to float
    internal : InternalDynamics or None
        Internal-dynamics check of the initially loaded run (None if it did not complete, without ``checks``, or
        where the paper's check does not apply: MuJoCo, and the joint-PD closed loops,
        :func:`dlcc.internal.applies_to`).
    """

    status: StudyStatus
    problem: Problem = field(repr=False)
    runs: dict[str, SimulationResult] = field(repr=False)
    coefficients: LoadCoefficients | None
    verification: Verification | None
    verification_additional: Verification | None
    exact: ExactCapacity | None
    timing_s: dict[str, float]
    internal: InternalDynamics | None = None


#: Simulations of the exact search besides the search_scan_points of its scan up to the guess, typical of the
#: shipped cases (one or two of the scan beyond the guess, four or five of the root finder). Only the progress
#: bar's estimate depends on it.
TYPICAL_SEARCH_STEPS = 6


def expected_simulations(case: Case, exact: bool = True) -> int:
    """Estimated number of simulations :func:`run_study` reports: the paper method's four and a typical search."""
    return 4 + (TYPICAL_SEARCH_STEPS + case.dlcc.search_scan_points if exact else 0)


#: Relative half-width of the bracket tried first around ``exact_near_kg`` (MuJoCo's exact DLCC is within
#: 0.5 % of the analytic one on the shipped cases, docs/mujoco.md).
NEAR_SPREAD = 0.01


def run_study(
    problem: Problem,
    exact: bool = True,
    on_simulation: Callable[[str, SimulationResult], None] | None = None,
    control: str = "closed_loop",
    simulator: Callable[[Problem, float], SimulationResult] | None = None,
    simulate_many: Callable[[Problem, list[float]], list[SimulationResult]] | None = None,
    workers: int | None = None,
    exact_near_kg: float | None = None,
    checks: bool = True,
    search_simulator: Callable[[Problem, float], SimulationResult] | None = None,
) -> StudyResult:
    """Run the paper's DLCC procedure on ``problem`` and, optionally, the exact search.

    Parameters
    ----------
    problem : Problem
    exact : bool
        Also run the exact capacity search.
    on_simulation : callable, optional
        Called as ``on_simulation(label, result)`` after every simulation (progress, logging).
    control : str
        ``"closed_loop"`` (the paper), or an open-loop baseline of :func:`dlcc.simulation.simulate`
        whose torques are computed for each run's own payload.
    simulator : callable, optional
        ``simulator(problem, payload_kg) -> SimulationResult`` used instead of the analytic
        :func:`dlcc.simulation.simulate` (the MuJoCo cross-check runs the same procedure on MuJoCo).
    simulate_many : callable, optional
        ``simulate_many(problem, payloads_kg) -> list of SimulationResult`` for independent runs at
        once (the no-load and loaded runs, the two verifications, the exact search's scans of
        payloads); default: ``simulator`` (or the analytic model) in ``workers`` threads.
    workers : int, optional
        Threads of the default ``simulate_many`` (default: the CPU count). The compiled integrator
        releases the GIL, so the analytic runs of a batch use every core.
    exact_near_kg : float, optional
        Where the exact DLCC is expected (MuJoCo: the analytic one). The payloads
        (1 ∓ :data:`NEAR_SPREAD`) × it are run first, at once, and the search's scan is spaced from the lower
        of them (default: from the paper method's (1 + C) m_e), so that a capacity anywhere above it needs no
        second scan for the stated resolution (spaced from the seed itself, a capacity just below it found every
        gap of the scan too wide: four more runs); the search is the same, and a boundary below or above them
        is still found.
    checks : bool
        Run the study's checks, which no DLCC figure depends on: the verification runs at both readings of
        eq. 19 (the paper's section 5-1 check) and the internal-dynamics check of the initially loaded run. A
        caller that reads neither (a sweep's row) can leave them out. The verification runs then run only as the
        exact search's known payloads, where it has any: with the exact search unseeded (no ``exact_near_kg``; a
        seeded search spaces its scan from the seed, so those two payloads would only add runs off its grid), when
        the arm is feasible without load. Otherwise the study has no ``paper_dlcc`` or ``paper_dlcc_additional``
        run, and ``verification``, ``verification_additional`` and ``internal`` are None.
    search_simulator : callable, optional
        ``search_simulator(problem, payload_kg) -> SimulationResult`` for the exact search's own runs, which
        may end a run after its first violation (all the search reads of an infeasible payload, whose margin is
        then that violation's depth: see :func:`dlcc.capacity.verify`). Default: the analytic model's
        :func:`dlcc.simulation.simulate` with ``stop_at_violation`` when neither ``simulator`` nor
        ``simulate_many`` is given (a :class:`dlcc.shared_runs.SharedRuns` offers
        :meth:`~dlcc.shared_runs.SharedRuns.stopping`), else whole runs from those.
    """
    t0 = time.perf_counter()
    spec = problem.case.dlcc
    runs: dict[str, SimulationResult] = {}

    def one(m: float) -> SimulationResult:
        return simulator(problem, m) if simulator is not None else simulate(problem, m, control=control)

    def many(payloads: list[float], search: bool = False) -> list[SimulationResult]:
        """The runs of ``payloads``; ``search``: the exact search's, which the analytic model ends after their
        first violation."""
        if search and search_simulator is not None:
            return thread_map(lambda m: search_simulator(problem, m), payloads, workers or os.cpu_count() or 1)
        if simulate_many is not None:
            return simulate_many(problem, payloads)
        if simulator is None:
            return simulate_batch(problem, payloads, control=control, workers=workers, stop_at_violation=search)
        return thread_map(one, payloads, workers or os.cpu_count() or 1)

    made: dict[float, SimulationResult] = {}  # payload -> its run: a payload asked again is not run again

    def sim_all(labelled: list[tuple[str, float]], search: bool = False) -> list[SimulationResult]:
        """Run independent payloads at once (``search``: the exact search's); report them in order, from this
        thread.

        A payload already run (C ≤ −1 clips both verifications to the no-load run's 0 kg) reuses its
        run, which is reported again under the new label: the simulation is deterministic.
        """
        payloads = [max(m, 0.0) for _, m in labelled]
        new = list(dict.fromkeys(m for m in payloads if m not in made))
        if new:
            made.update(zip(new, many(new, search), strict=True))
        out = [made[m] for m in payloads]
        for (label, _), r in zip(labelled, out, strict=True):
            if on_simulation is not None:
                on_simulation(label, r)
        return out

    no_load, initial = RunLabel.NO_LOAD, RunLabel.INITIAL_LOAD
    runs[no_load], runs[initial] = sim_all([(no_load, 0.0), (initial, spec.initial_payload_kg)])
    coeffs = load_coefficients(runs[no_load], runs[initial], spec.accuracy_bound_m, spec.initial_payload_kg)
    t_method = time.perf_counter()
    paper, additional = RunLabel.PAPER_DLCC, RunLabel.PAPER_DLCC_ADDITIONAL
    feasible_without_load = verify(runs[no_load], spec.accuracy_bound_m).margin >= 0.0  # else the exact DLCC is 0 kg
    ver = ver_add = None
    seeded = exact_near_kg is not None and exact_near_kg > 0.0
    if checks or (exact and feasible_without_load and not seeded):
        runs[paper], runs[additional] = sim_all(
            [(paper, coeffs.dlcc_as_printed_kg), (additional, coeffs.dlcc_additional_kg)])
        ver = verify(runs[paper], spec.accuracy_bound_m)
        ver_add = verify(runs[additional], spec.accuracy_bound_m)
    t_verify = time.perf_counter()
    found: ExactCapacity | None = None
    if exact:
        searched: dict[float, SimulationResult] = {}

        def run_exact_batch(payloads: list[float]) -> list[SimulationResult]:
            labelled = [(f"{EXACT_SEARCH_PREFIX}{len(searched) + 1 + i}", m) for i, m in enumerate(payloads)]
            out = sim_all(labelled, search=True)
            searched.update(zip(payloads, out, strict=True))
            return out

        known = {r.payload_kg: r for r in runs.values()}
        if seeded and feasible_without_load:  # else the answer is 0 kg
            near = [exact_near_kg * (1.0 - NEAR_SPREAD), exact_near_kg * (1.0 + NEAR_SPREAD)]
            known.update(zip(near, run_exact_batch(near), strict=True))
        if exact_near_kg:
            guess = exact_near_kg * (1.0 - NEAR_SPREAD)  # the scan's last point is the lower of `near`
        else:
            guess = max(coeffs.dlcc_additional_kg, spec.initial_payload_kg)
        found = exact_capacity(problem, guess, run=lambda m: run_exact_batch([m])[0], known=known,
                               run_batch=run_exact_batch, batch_size=workers or os.cpu_count() or 1)
        if found.status != SearchStatus.INFEASIBLE_WITHOUT_LOAD:
            runs[RunLabel.EXACT_DLCC] = searched.get(found.payload_kg) or known[found.payload_kg]
    loaded = runs[initial]
    internal = internal_dynamics(problem, loaded) if checks and internal_applies_to(problem, loaded) else None
    t_end = time.perf_counter()
    status = StudyStatus.OK
    if not coeffs.coefficient >= 0.0:  # C < 0 (NaN cannot reach here: load_coefficients refuses it)
        status = StudyStatus.INFEASIBLE_INITIAL_LOAD
    if not feasible_without_load:  # the exact search's answer too (SearchStatus.INFEASIBLE_WITHOUT_LOAD)
        status = StudyStatus.INFEASIBLE_WITHOUT_LOAD
    timing = {"paper_method": t_method - t0, "verification": t_verify - t_method,
              "exact_search": t_end - t_verify, "total": t_end - t0}
    return StudyResult(status, problem, runs, coeffs, ver, ver_add, found, timing, internal)
