"""Dynamic load carrying capacity: the check of a run against both bounds, and an exact search.

The paper's method, its load coefficients (eqs. 11–19), is :mod:`dlcc.coefficients`.

The exact DLCC is the largest payload m* such that every payload in [0, m*]
keeps every joint torque within U± and the deviation within R_p at every output
instant of its closed-loop simulation. Undamped ringing makes feasibility
non-monotone in the payload (a heavier payload can be feasible again), and a
designer needs every lighter payload to work too, so it is found by a scan
upward from zero at a stated resolution, then a bracketing search on a
continuous margin at the scan's first failure, two payloads at a time around
its interpolated root (:func:`exact_capacity`); heavier payloads found feasible
again are reported, never taken. The analytic model's search runs stop at the
end of their first violation (:func:`dlcc.simulation.simulate`'s
``stop_at_violation``): the payload is infeasible, and the violation's depth is
the margin the root interpolation reads.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from dlcc.coefficients import Binding, json_number
from dlcc.columns import column_max
from dlcc.problem import Problem
from dlcc.simulation import RunStatus, SimulationResult, simulate


@dataclass(frozen=True)
class Verification:
    """Constraint margins of one run (the paper's section 5-1 check)."""

    payload_kg: float
    status: RunStatus  # of the run checked
    peak_deviation_m: float
    accuracy_bound_m: float
    peak_torque_usage: list[float]  # per joint, max_t |τ + k2 θ̇| / k1 (1 = on a bound)
    peak_torque_nm: list[float]
    feasible: bool
    binding: Binding | None
    margin: float
    message: str = ""  # why the run did not complete (diverged, step size): the run's own message; else empty

    def to_dict(self) -> dict:
        """Plain values (``binding`` a dict); :func:`dlcc.report.plain_json` makes ±inf/NaN JSON-safe."""
        return {"payload_kg": self.payload_kg, "status": self.status, "peak_deviation_m": self.peak_deviation_m,
                "accuracy_bound_m": self.accuracy_bound_m, "peak_torque_usage": list(self.peak_torque_usage),
                "peak_torque_nm": list(self.peak_torque_nm), "feasible": self.feasible,
                "binding": None if self.binding is None else self.binding.to_dict(), "margin": self.margin,
                "message": self.message}

    @classmethod
    def from_dict(cls, data: dict | None) -> Verification | None:
        """The inverse of :meth:`to_dict`, also of its JSON form (None for None)."""
        if data is None:
            return None
        try:
            status = RunStatus(data["status"])
        except ValueError:
            status = RunStatus.UNKNOWN
        return cls(json_number(data["payload_kg"]), status, json_number(data["peak_deviation_m"]),
                   json_number(data["accuracy_bound_m"]), [json_number(v) for v in data["peak_torque_usage"]],
                   [json_number(v) for v in data["peak_torque_nm"]], bool(data["feasible"]),
                   Binding.from_dict(data.get("binding")), json_number(data["margin"]), data.get("message", ""))


def verify(run: SimulationResult, accuracy_bound_m: float) -> Verification:
    """Check a run against both constraints at every output instant.

    The margin is min(1 − peak deviation / R_p, min_i (1 − peak torque usage_i)),
    ≥ 0 exactly when the run is feasible; a diverged run has margin −1, and so has a completed run with a
    non-finite deviation or torque usage (a NaN would otherwise compare as neither feasible nor not). A run
    stopped after its first violation (``RunStatus.STOPPED_INFEASIBLE``) is judged on the instants it has: its
    margin, negative, is that violation's depth (the whole run's is at most that).
    """
    if not run.completed and run.status != RunStatus.STOPPED_INFEASIBLE:
        return Verification(run.payload_kg, run.status, float("nan"), accuracy_bound_m, [], [], False,
                            None, -1.0, run.message)
    dev = run.deviation_norm_m
    usage = run.torque_usage
    acc_margin = 1.0 - dev.max() / accuracy_bound_m
    peak_usage = column_max(usage)
    joint_margin = 1.0 - peak_usage
    margin = float(min(acc_margin, joint_margin.min()))
    if not (np.isfinite(acc_margin) and np.all(np.isfinite(joint_margin))):
        margin = -1.0
    if joint_margin.min() <= acc_margin:
        i = int(np.argmin(joint_margin))
        binding = Binding("torque", i + 1, float(run.t_s[np.argmax(usage[:, i])]))
    else:
        binding = Binding("accuracy", None, float(run.t_s[np.argmax(dev)]))
    return Verification(
        payload_kg=run.payload_kg, status=run.status, peak_deviation_m=float(dev.max()),
        accuracy_bound_m=accuracy_bound_m, peak_torque_usage=peak_usage.tolist(),
        peak_torque_nm=column_max(np.abs(run.torque_nm)).tolist(), feasible=margin >= 0.0,
        binding=binding, margin=margin)


class SearchStatus(StrEnum):
    """How the exact search ended (a ``str``: compares equal to, and serializes as, its value)."""

    FOUND = "found"
    #: Even the unloaded arm violates a constraint: the capacity is 0 kg.
    INFEASIBLE_WITHOUT_LOAD = "infeasible_without_load"
    #: Feasible up to the search limit (``search_max_kg``).
    NOT_BRACKETED = "not_bracketed"


@dataclass(frozen=True)
class ExactCapacity:
    """Result of the exact search.

    Attributes
    ----------
    status : SearchStatus
        Found, infeasible without load, or not bracketed (feasible up to the
        search limit).
    payload_kg : float
        Largest payload verified feasible (lower end of the final bracket).
    upper_kg : float
        Smallest payload found infeasible (upper end); upper − lower ≤ tolerance when found.
    binding : Binding or None
        The constraint that binds just above the capacity (not bracketed: the constraint closest to binding at
        ``payload_kg``, which binds nothing; the search limit set the figure).
    evaluations : list of (payload_kg, margin)
        Every payload whose margin the search used, including the ``known`` runs.
    simulations : int
        Simulations the search itself ran and used (``evaluations`` less the ``known`` runs).
    non_monotone : bool
        A payload above the capacity was found feasible again: the feasible set is not an interval,
        and the capacity reported is the first boundary above zero.
    feasible_above_kg : tuple of float
        The payloads above the first failure that were evaluated and found feasible (sorted): reported,
        never taken as the capacity.
    scan_resolution_kg : float
        Largest gap between the payloads verified feasible in [0, capacity] (zero included), at most
        capacity / (search_scan_points + 1) + tolerance: an infeasible window narrower than this can be
        missed (not bracketed: in [0, the search limit]; nan when ``search_scan_points`` is 0 or the arm is infeasible
        without load).
    upper_failure : str
        Where the run at ``upper_kg`` did not complete (it diverged: the model's range, not a constraint, ends the
        capacity; ``binding`` is then None), its message; else empty.
    unused_simulations : int
        Payloads the search ran in a batch above that batch's first failure, on another core, and dropped (not in
        ``evaluations``, not counted in ``simulations``), so that the evaluations are the same on every machine.
    """

    status: SearchStatus
    payload_kg: float
    upper_kg: float
    binding: Binding | None
    evaluations: list[tuple[float, float]]
    simulations: int = 0
    non_monotone: bool = False
    feasible_above_kg: tuple[float, ...] = ()
    scan_resolution_kg: float = float("nan")
    upper_failure: str = ""
    unused_simulations: int = 0

    def to_dict(self) -> dict:
        """The ``exact`` entry of ``result.json`` (plain values; ±inf/NaN as floats)."""
        return {"status": self.status, "payload_kg": self.payload_kg, "upper_kg": self.upper_kg,
                "binding": None if self.binding is None else self.binding.to_dict(),
                "upper_failure": self.upper_failure, "unused_simulations": self.unused_simulations,
                "simulations": self.simulations, "non_monotone": self.non_monotone,
                "feasible_above_kg": list(self.feasible_above_kg), "scan_resolution_kg": self.scan_resolution_kg,
                "evaluations": [{"payload_kg": m, "margin": g} for m, g in self.evaluations]}

    @classmethod
    def from_dict(cls, data: dict | None) -> ExactCapacity | None:
        """The inverse of :meth:`to_dict`, also of its JSON form (None for None)."""
        if data is None:
            return None
        return cls(SearchStatus(data["status"]), json_number(data["payload_kg"]), json_number(data["upper_kg"]),
                   Binding.from_dict(data.get("binding")),
                   [(json_number(e["payload_kg"]), json_number(e["margin"])) for e in data.get("evaluations", [])],
                   int(data.get("simulations", 0)), bool(data.get("non_monotone", False)),
                   tuple(json_number(m) for m in data.get("feasible_above_kg", [])),
                   json_number(data.get("scan_resolution_kg")), data.get("upper_failure", ""),
                   int(data.get("unused_simulations", 0)))


def capacity_ending(status: str | None, binding_words: str, upper_failure: str = "", upper_kg: float = float("nan"),
                    detail: bool = True) -> tuple[str, str]:
    """How a table shows an exact capacity: the prefix of its value, and what ended it.

    Feasible up to ``[dlcc] search_max_kg`` (not bracketed): "≥ ", and no constraint binds (``binding_words``, the
    constraint closest to binding there, is named as that); ended by a run that did not complete (``upper_failure``,
    :attr:`ExactCapacity.upper_failure`): that run, and with ``detail`` its message; else "" and ``binding_words``.
    """
    if status == SearchStatus.NOT_BRACKETED:
        return "≥ ", f"none below the search limit (closest there: {binding_words})"
    if upper_failure:
        return "", f"none: the run at {upper_kg:.4g} kg did not complete" + (f": {upper_failure}" if detail else "")
    return "", binding_words


#: Payloads per round of the exact search beyond its first batch: the scan above the guess, and the bisection's
#: pairs (``bracket_in_batches``). Fixed, not the worker count, so that the evaluations are the same on every
#: machine; with two cores or more a round costs one simulation time.
BRACKET_BATCH = 2


def exact_capacity(
    problem: Problem,
    guess_kg: float,
    tolerance_kg: float | None = None,
    max_kg: float | None = None,
    progress: Callable[[float, float], None] | None = None,
    run: Callable[[float], SimulationResult] | None = None,
    known: dict[float, SimulationResult] | None = None,
    run_batch: Callable[[list[float]], list[SimulationResult]] | None = None,
    batch_size: int | None = None,
) -> ExactCapacity:
    """Largest payload m such that every payload in [0, m] satisfies both constraints at every instant.

    A scan first, then a bisection at its first failure (module docstring):

    1. **Scan** the grid k Δ, k = 1, 2, … with Δ = ``guess_kg`` / (``search_scan_points`` + 1), upward (the
       grid up to the guess in one batch, then :data:`BRACKET_BATCH` points at a time), until a payload fails or
       ``max_kg`` is reached; beyond the guess the grid is geometric (ratio 1 + 1 / (``search_scan_points`` + 1)),
       so that the spacing stays payload / (``search_scan_points`` + 1) and a guess far too low costs a few
       batches. Below
       the first failure f the scan is refined (at f / (``search_scan_points`` + 1)) until no gap between
       evaluated payloads is wider than that (a guess far too high).
    2. **Bisect** between the lowest failure and the heaviest feasible payload below it, :data:`BRACKET_BATCH`
       payloads per round placed around the interpolated root of the margin, to ``tolerance_kg``. A failure
       found below a boundary always moves the boundary down. Neither the evaluations nor the capacity
       depend on ``batch_size`` (the machine's cores): it only sets whether a batch runs at once.
    3. **Resolution**: if the payloads verified in [0, m] are farther apart than m / (``search_scan_points`` + 1)
       plus the tolerance (a guess far above the capacity), scan [0, m] at that spacing too, and bisect again
       below a failure.

    The result depends on the case (and ``guess_kg``, ``known``) only, never on where a root finder went:
    ``known`` runs and every evaluation can only lower the capacity. Heavier payloads found feasible again are
    reported in ``feasible_above_kg``.

    Parameters
    ----------
    problem : Problem
    guess_kg : float
        Expected capacity (for example the paper-method value): sets the scan's spacing.
    tolerance_kg : float, optional
        Final bracket width; default ``case.dlcc.search_tolerance_kg``.
    max_kg : float, optional
        Search limit; default ``case.dlcc.search_max_kg``.
    progress : callable, optional
        Called as ``progress(payload_kg, margin)`` after each simulation.
    run : callable, optional
        ``run(payload_kg) -> SimulationResult`` for the bisection; default :func:`dlcc.simulation.simulate`.
    known : dict of payload_kg to SimulationResult, optional
        Runs already made (no-load, initial load, verification): they count as evaluated payloads.
    run_batch : callable, optional
        ``run_batch(payloads_kg) -> list of SimulationResult`` for the scans, whose payloads are independent
        of each other (default: ``run`` one after the other).
    batch_size : int, optional
        The workers ``run_batch`` has: with 2 or more the batches of :data:`BRACKET_BATCH` payloads run at once
        (their payloads above a failure are then dropped), with 1 (or no ``run_batch``) one at a time up to
        the first failure. Default: at once when ``run_batch`` is given.
    """
    tol = tolerance_kg or problem.case.dlcc.search_tolerance_kg
    scan = problem.case.dlcc.search_scan_points
    limit = max_kg or problem.case.dlcc.search_max_kg
    bound = problem.case.dlcc.accuracy_bound_m
    runner = run or (lambda m: simulate(problem, m))
    batch_runner = run_batch or (lambda ms: [runner(m) for m in ms])
    evals: list[tuple[float, float]] = []
    last: dict[float, Verification] = {}
    unused = 0  # payloads run in a batch above its first failure, whose results are dropped

    def record(m: float, result: SimulationResult) -> float:
        v = verify(result, bound)
        evals.append((m, v.margin))
        last[m] = v
        return v.margin

    def margin(m: float) -> float:
        for m_done, g in evals:  # the bracket's ends are read back, not run again
            if m_done == m:
                return g
        g = record(m, runner(m))
        if progress is not None:
            progress(m, g)
        return g

    def evaluate(payloads: list[float]) -> int:
        """Simulate the payloads not within tol / 2 of one already evaluated; how many were new."""
        new = [m for m in payloads if min(abs(m - e) for e, _ in evals) > 0.5 * tol]
        for m, result in zip(new, batch_runner(new) if len(new) > 1 else [runner(m) for m in new], strict=True):
            g = record(m, result)
            if progress is not None:
                progress(m, g)
        return len(new)

    one_at_a_time = run_batch is None or (batch_size is not None and batch_size <= 1)

    def evaluate_upward(payloads: list[float]) -> int:
        """Simulate the new payloads in increasing order up to the first failure; how many were kept.

        Payloads above a failure cannot move the first boundary, so one at a time they are not run; in a
        batch they run at once and their results are dropped. Either way the evaluations, and so the
        capacity, are the same.
        """
        new: list[float] = []
        for m in sorted(payloads):  # none within tol / 2 of one evaluated, and no payload twice in a batch
            if min(abs(m - e) for e, _ in evals) > 0.5 * tol and all(abs(m - n) > 1e-3 * tol for n in new):
                new.append(m)
        results = batch_runner(new) if len(new) > 1 and not one_at_a_time else None
        kept = 0
        for i, m in enumerate(new):
            g = record(m, results[i] if results is not None else runner(m))
            kept += 1
            if progress is not None:
                progress(m, g)
            if g < 0.0:
                break
        if results is not None:
            nonlocal unused
            unused += len(new) - kept
        return kept

    def lowest_failure() -> float | None:  # within the search's range: a known run above its limit brackets nothing
        return min((m for m, g in evals if g < 0.0 and m <= limit), default=None)

    def coarsest_gap(upto: float) -> float:
        """Largest gap between the payloads evaluated in [0, upto] (zero included)."""
        below = sorted({0.0, *(m for m, _ in evals if m <= upto)})
        return float(max(np.diff(below), default=0.0))

    for m, result in sorted((known or {}).items()):  # runs the study already made
        record(m, result)
    n_known = len(evals)
    if margin(0.0) < 0.0:
        return ExactCapacity(SearchStatus.INFEASIBLE_WITHOUT_LOAD, 0.0, 0.0, last[0.0].binding, evals,
                             len(evals) - n_known, upper_failure=last[0.0].message)
    # 1. the scan, upward from zero, until the first failure
    points_per_batch = scan + 1
    guess = float(guess_kg) if np.isfinite(guess_kg) and guess_kg > 0.0 else 4.0 * tol
    step = min(max(guess, 4.0 * tol), limit) / points_per_batch
    top, scanned = 0.0, 0
    while True:
        bad = lowest_failure()
        first = scanned == 0
        grid, width = [], points_per_batch if first else BRACKET_BATCH
        while len(grid) < width and top < limit:
            # uniform up to the guess, then geometric: the spacing stays payload / (scan + 1)
            top = min(top + (step if scanned < points_per_batch else top / points_per_batch), limit)
            grid.append(top)
            scanned += 1
        todo = [m for m in grid if bad is None or m < bad]  # nothing above a known failure is needed
        # the grid up to the guess in full (payloads feasible again above a failure are reported), beyond it
        # BRACKET_BATCH at a time up to the first failure: the same evaluations on every machine
        if first:
            evaluate(todo)
        else:
            evaluate_upward(todo)
        if lowest_failure() is not None:
            break
        if top >= limit:
            lo = max(m for m, _ in evals if m <= limit)
            return ExactCapacity(SearchStatus.NOT_BRACKETED, lo, float("inf"), last[lo].binding, evals,
                                 len(evals) - n_known,
                                 scan_resolution_kg=coarsest_gap(lo) if scan > 0 else float("nan"),
                                 unused_simulations=unused)

    def first_boundary() -> tuple[float, float]:
        """Lowest infeasible payload evaluated, and the largest feasible one below it."""
        bad = lowest_failure()
        return max(m for m, g in evals if g >= 0.0 and m < bad), bad

    def too_coarse(upto: float) -> bool:
        """A gap in [0, upto] wider than upto / (scan + 1), beyond the tolerance (a grid point within tol / 2 of
        a payload already evaluated is not run again, so a gap can exceed the spacing by up to tol)."""
        return scan > 0 and coarsest_gap(upto) > upto / points_per_batch + tol

    def predicted_root(lo: float, hi: float) -> float:
        """Where the margin crosses zero in [lo, hi]: inverse quadratic interpolation through the bracket's ends
        and the nearest payload evaluated beyond them if it lies within one bracket width of the bracket, else
        regula falsi, else the midpoint. A run stopped after its first violation counts with that violation's
        depth (the whole run's margin is at most that).

        A farther third point fits a curvature over a range where the margin often has a kink (another
        constraint or peak instant binds there): MuJoCo's search seeded at ±1 % of the analytic capacity has its
        nearest other payload at about 0.8 of it, and through it the first prediction of case 2's
        ``fe_feedforward_pd`` missed by six times the secant's error (11 runs against 8; docs/speed.md).
        """
        g_lo, g_hi = margin(lo), margin(hi)  # both evaluated already: read back, not run
        if not g_lo > g_hi:
            return 0.5 * (lo + hi)
        secant = lo + (hi - lo) * g_lo / (g_lo - g_hi)
        reach = hi - lo
        others = [(abs(m - 0.5 * (lo + hi)), m, g) for m, g in evals
                  if (lo - reach <= m < lo) or (hi < m <= hi + reach)]
        if not others:
            return secant
        _, m3, g3 = min(others)
        pts = ((lo, g_lo), (hi, g_hi), (m3, g3))
        if len({g for _, g in pts}) < 3:
            return secant
        root = sum(m * np.prod([gj / (gj - g) for mj, gj in pts if mj != m]) for m, g in pts)
        return float(root) if lo < root < hi else secant

    def bracket_in_batches() -> None:
        """Shrink the first boundary's bracket to ``tol``, two payloads (:data:`BRACKET_BATCH`) per batch.

        A batch spreads its payloads over ±δ around the predicted root (``predicted_root``). δ starts
        at a tenth of the bracket, shrinks fivefold after a batch that bracketed the root (the root of a
        narrower bracket is predicted better) and is never below 0.45 tol, so that the last batch closes the
        bracket. After a batch that missed, the next runs the predicted root and the bracket's midpoint,
        which at least halves it. A batch's payloads count up to its first failure (``evaluate_upward``), so
        the evaluations do not depend on the cores. Only the signs of the margins decide the capacity: the
        spread sets the cost (2–4 batches on the shipped cases, where Brent's method took 5–6 evaluations one
        after the other).
        """
        fraction, missed = 0.1, False
        edge = 0.5 * tol * 1.01  # evaluate() skips payloads within tol / 2 of one already evaluated
        while True:
            lo, hi = first_boundary()
            span = hi - lo
            if span <= tol:
                return
            root = predicted_root(lo, hi)
            half = max(0.45 * tol, fraction * span)
            points = [root, 0.5 * (lo + hi)] if missed else [root - half, root + half]
            points = [float(m) for m in np.clip(points, lo + edge, hi - edge)]
            if span <= 2.0 * edge or not evaluate_upward(points):
                mid = 0.5 * (lo + hi)  # nothing new to run there: one bisection step, which moves an end
                g = margin(mid)
                if first_boundary() == (lo, hi):  # cannot happen with finite margins (verify() makes them so)
                    raise RuntimeError(f"exact search: the margin at {mid} kg is {g}, which moves no bracket end")
                continue
            new_lo, new_hi = first_boundary()
            if missed:
                missed = False
            elif new_hi - new_lo <= 2.0 * half * (1.0 + 1e-9):
                fraction = max(0.2 * fraction, 1e-3)
            else:
                missed = True

    while True:
        # the scan refined below its first failure until its spacing is at most failure / (scan + 1)
        lo, hi = first_boundary()
        while too_coarse(hi):
            if not evaluate([float(m) for m in np.linspace(0.0, hi, points_per_batch + 1)[1:-1]]):
                break  # every grid point is within tol / 2 of a payload evaluated: as fine as it gets
            lo, hi = first_boundary()
        # 2. the bisection at the first failure
        bracket_in_batches()
        lo, hi = first_boundary()
        # 3. every payload in [0, lo] checked at the stated resolution
        if not too_coarse(lo):
            break
        if not evaluate([float(m) for m in np.linspace(0.0, lo, points_per_batch + 1)[1:-1]]) \
                or first_boundary() == (lo, hi):
            break
    lo, hi = first_boundary()
    above = tuple(sorted(m for m, g in evals if g >= 0.0 and m > hi))
    resolution = coarsest_gap(lo) if scan > 0 else float("nan")
    return ExactCapacity(SearchStatus.FOUND, lo, hi, last[hi].binding, evals, len(evals) - n_known, bool(above), above,
                         resolution, last[hi].message, unused)
