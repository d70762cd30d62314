"""DLCC coefficients against hand computations, and the exact search on a known margin."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from dlcc.capacity import exact_capacity, verify
from dlcc.coefficients import load_coefficients
from dlcc.errors import SimulationDivergedError
from dlcc.simulation import SAMPLED_FIELDS, SimulationResult
from tests.cases import reduced_problem


def _run(payload, dev, tau, rate=None, k1=10.0, k2=1.0):
    tau = np.asarray(tau, dtype=float)
    m, n = tau.shape
    rate = np.zeros((m, n)) if rate is None else np.asarray(rate, dtype=float)
    t = np.linspace(0.0, 1.0, m)
    tip = np.stack([np.asarray(dev, dtype=float), np.zeros(m)], axis=1)
    zeros = np.zeros((m, 2))
    return SimulationResult("completed", "", payload, payload, t, np.zeros((m, 2 + n)), np.zeros((m, 2 + n)),
                            np.zeros((m, 2 + n)), tau, k1 - k2 * rate, -k1 - k2 * rate, tip, zeros, zeros,
                            np.zeros((m, n)))


def test_coefficients_match_a_hand_computation():
    # three path points, two joints; U± = ±10 − 1·θ̇
    nl = _run(0.0, [0.001, 0.004, 0.002], [[1.0, 2.0], [2.0, -1.0], [0.0, 0.0]])
    e = _run(0.5, [0.002, 0.006, 0.005], [[3.0, 3.0], [1.0, -2.0], [0.0, 4.0]], rate=[[0, 0], [2, 0], [0, 0]])
    c = load_coefficients(nl, e, accuracy_bound_m=0.03, initial_payload_kg=0.5)
    # eq. 12: denominator max Def_e − max Def_nl = 0.006 − 0.004 = 0.002
    assert c.accuracy_denominator_m == pytest.approx(0.002)
    np.testing.assert_allclose(c.accuracy, [(0.03 - 0.002) / 0.002, (0.03 - 0.006) / 0.002,
                                            (0.03 - 0.005) / 0.002])
    # eq. 15–17, joint 1 at j = 0: τ_e = 2 > 0, τ⁺ = 10 − 3 = 7 → 3.5
    # joint 1 at j = 1: τ_e = −1 < 0, U⁻ = −10 − 2 = −12, τ⁻ = −12 − 1 = −13 → 13 (sign-correct)
    # joint 2 at j = 1: τ_e = −1, τ⁻ = −10 + 2 = −8 → 8;  at j = 2: τ_e = 4, τ⁺ = 10 − 4 = 6 → 1.5
    assert c.torque[0, 0] == pytest.approx(3.5)
    assert c.torque[1, 0] == pytest.approx(13.0)
    assert c.torque[1, 1] == pytest.approx(8.0)
    assert c.torque[2, 1] == pytest.approx(1.5)
    assert c.torque[2, 0] == np.inf  # τ_e = 0: the load does not load this joint here
    # as printed, eq. 16 takes τ⁺ = U⁺ − τ = 8 − 1 = 7 with τ_e = −1 → −7
    assert c.torque_as_printed[1, 0] == pytest.approx(-7.0)
    assert c.coefficient == pytest.approx(1.5)
    assert c.binding.constraint == "torque" and c.binding.joint == 2 and c.binding.time_s == 1.0
    assert c.dlcc_as_printed_kg == pytest.approx(0.75)
    assert c.dlcc_additional_kg == pytest.approx(1.25)


def test_accuracy_binds_and_non_positive_denominator_is_unbounded():
    nl = _run(0.0, [0.01, 0.02], [[1.0], [1.0]])
    e = _run(0.5, [0.015, 0.025], [[1.1], [1.1]])
    c = load_coefficients(nl, e, 0.03, 0.5)
    assert c.binding.constraint == "accuracy" and c.coefficient == pytest.approx(1.0)
    e2 = _run(0.5, [0.015, 0.019], [[1.1], [1.1]])  # the load lowers the peak deviation
    c2 = load_coefficients(nl, e2, 0.03, 0.5)
    assert c2.accuracy_unbounded and np.all(np.isinf(c2.accuracy)) and c2.binding.constraint == "torque"


def test_a_loaded_run_beyond_a_bound_the_load_does_not_move_has_no_capacity():
    """Eq. 12 with a denominator ≤ 0 and eq. 17 with τ_e = 0 take their limits as the denominator falls to 0⁺:
    no limit where the initially loaded run is within the bound, −∞ where it is already beyond it, so that C < 0
    says the initial load violates it (a +∞ there once hid the violation: C = 8, a capacity of 4 kg)."""
    nl = _run(0.0, [0.0, 0.02, 0.03, 0.02], [[1.0]] * 4)
    e = _run(0.5, [0.0, 0.02, 0.025, 0.02], [[2.0]] * 4)  # the load lowers the peak, which is beyond R_p
    c = load_coefficients(nl, e, accuracy_bound_m=0.01, initial_payload_kg=0.5)
    assert c.accuracy_unbounded
    np.testing.assert_array_equal(c.accuracy, [np.inf, -np.inf, -np.inf, -np.inf])
    assert c.coefficient == -np.inf and c.binding.constraint == "accuracy" and c.binding.time_s == pytest.approx(1 / 3)
    # τ_e = 0 at every instant, the loaded torque beyond U⁺ = 10 N·m at the second: C_a = −∞ there, +∞ elsewhere
    nl = _run(0.0, [0.0, 0.001, 0.0], [[5.0], [12.0], [5.0]])
    e = _run(0.5, [0.0, 0.002, 0.0], [[5.0], [12.0], [5.0]])
    c = load_coefficients(nl, e, accuracy_bound_m=0.01, initial_payload_kg=0.5)
    np.testing.assert_array_equal(c.torque[:, 0], [np.inf, -np.inf, np.inf])
    assert c.coefficient == -np.inf and c.binding.constraint == "torque" and c.binding.time_s == 0.5
    # and beyond U⁻ = −10 N·m (the nearer bound's head-room: τ_e = 0 picks neither side), exactly on U⁺ (0 / 0⁺ = 0)
    for torque_nm, expected in ((-12.0, -np.inf), (10.0, 0.0)):
        nl = _run(0.0, [0.0, 0.001, 0.0], [[5.0], [torque_nm], [5.0]])
        e = _run(0.5, [0.0, 0.002, 0.0], [[5.0], [torque_nm], [5.0]])
        c = load_coefficients(nl, e, accuracy_bound_m=0.01, initial_payload_kg=0.5)
        np.testing.assert_array_equal(c.torque[:, 0], [np.inf, expected, np.inf])
        assert c.coefficient == expected


@pytest.mark.parametrize("field", ["deviation", "torque"])
def test_a_non_finite_sample_in_a_completed_run_is_refused_with_its_time(field):
    nl = _run(0.0, [0.001, 0.002, 0.001], [[1.0], [1.0], [1.0]])
    dev, tau = [0.001, 0.003, 0.001], [[2.0], [2.0], [2.0]]
    if field == "deviation":
        dev[1] = np.nan
    else:
        tau[1][0] = np.inf
    with pytest.raises(SimulationDivergedError, match=f"initial-load run has a non-finite {field} at t = 0.5000 s"):
        load_coefficients(nl, _run(0.5, dev, tau), accuracy_bound_m=0.01, initial_payload_kg=0.5)


def test_verify_margins():
    r = _run(1.0, [0.01, 0.02], [[5.0, -9.0], [2.0, 0.0]], rate=[[0, 1.5], [0, 0]])
    v = verify(r, 0.03)
    # joint 2 at t0: |τ + k2 θ̇| / k1 = |−9 + 1.5| / 10 = 0.75
    np.testing.assert_allclose(v.peak_torque_usage, [0.5, 0.75])
    assert v.margin == pytest.approx(0.25) and v.feasible and v.binding.joint == 2


def test_exact_search_finds_a_known_capacity_to_tolerance():
    """A synthetic plant whose torque grows linearly with the payload: capacity 2.345 kg."""
    p = reduced_problem("case1", duration_s=0.2)

    def runner(m):
        return _run(m, [0.0, 0.0], [[1.0 + 3.0 * m, 0.0], [0.0, 0.0]], k1=1.0 + 3.0 * 2.345, k2=0.0)

    found = exact_capacity(p, guess_kg=0.5, tolerance_kg=1e-3, run=runner)
    assert found.status == "found"
    assert found.payload_kg <= 2.345 < found.upper_kg and found.upper_kg - found.payload_kg <= 1e-3
    # the scan from zero (15 payloads from a guess 4.7× too low) and about 9 of the root finder
    assert len(found.evaluations) < 30


def test_exact_search_stops_at_the_first_boundary_when_feasibility_is_not_monotone():
    """Feasible on [0, 2] and again on [3.2, 5] (as ringing can make it): the capacity is 2, not 5.

    The lighter-payload scan (4 points below the capacity) sees gaps wider than capacity / 5."""
    p = reduced_problem("case1", duration_s=0.2)

    def runner(m):
        usage = 0.5 * m if m <= 3.2 else (0.5 + 0.2 * abs(m - 3.75) if m <= 5.0 else 2.0)
        return _run(m, [0.0, 0.0], [[usage, 0.0], [0.0, 0.0]], k1=1.0, k2=0.0)

    known = {0.0: runner(0.0), 4.0: runner(4.0)}  # a feasible point beyond the gap, as a study may hold
    found = exact_capacity(p, guess_kg=3.5, tolerance_kg=1e-3, run=runner, known=known)
    assert found.status == "found" and found.payload_kg <= 2.0 < found.upper_kg <= 2.001
    assert found.non_monotone
    assert found.feasible_above_kg and all(3.2 < m <= 5.0 for m in found.feasible_above_kg)
    assert 4.0 in found.feasible_above_kg  # the known feasible point beyond the gap is reported, not taken
    assert 0.0 < found.scan_resolution_kg <= found.payload_kg / 5 + 1e-12


@pytest.mark.parametrize("guess_kg", [0.3, 1.0, 3.0, 12.0])
def test_exact_search_finds_an_infeasible_window_below_the_boundary_from_any_guess(guess_kg):
    """Feasible on [0, 0.75), infeasible on [0.75, 1.1], feasible again up to 2 (ringing can do this).

    The capacity is 0.75 kg whatever the guess that spaces the scan: the scan runs upward from zero and
    the resolution stated is never coarser than capacity / (search_scan_points + 1), so a window this wide
    (0.35 kg, against a resolution ≤ 0.15 kg) cannot be missed; the heavier feasible payloads are reported."""
    p = reduced_problem("case1", duration_s=0.2)

    def runner(m):
        usage = 0.5 * m if m < 0.75 else (1.5 if m <= 1.1 else (0.45 * m if m <= 2.0 else 2.0))
        return _run(m, [0.0, 0.0], [[usage, 0.0], [0.0, 0.0]], k1=1.0, k2=0.0)

    found = exact_capacity(p, guess_kg=guess_kg, tolerance_kg=1e-3, run=runner, known={0.0: runner(0.0)},
                           run_batch=lambda ms: [runner(m) for m in ms], batch_size=2)
    assert found.status == "found"
    assert found.payload_kg < 0.75 <= found.upper_kg and found.upper_kg - found.payload_kg <= 1e-3
    assert found.scan_resolution_kg <= found.payload_kg / 5 + 1e-12
    assert all(m < found.payload_kg or m >= 0.75 for m, g in found.evaluations if g < 0.0)
    assert found.non_monotone == bool(found.feasible_above_kg)
    assert all(1.1 < m <= 2.0 for m in found.feasible_above_kg)
    if guess_kg >= 3.0:  # its scan steps over the window into the feasible-again region, which is reported
        assert found.non_monotone
    assert len(found.evaluations) < 40


def test_exact_search_ends_when_a_known_payload_sits_just_off_its_grid():
    """The study's own runs as known payloads: m_e = 0.5 kg and C = 1.499 put (1 + C) m_e = 1.2495 kg, the guess,
    within tol / 2 of a grid point, which is then never run again. The refinement once waited for that point for
    ever; it must end, at the capacity (1.1 kg here), in a bounded number of simulations."""
    p = reduced_problem("case1", duration_s=0.2)
    count = {"n": 0}

    def runner(m):
        count["n"] += 1
        assert count["n"] < 200, "the search does not end"
        return _run(m, [0.0, 0.0], [[m / 1.1, 0.0], [0.0, 0.0]], k1=1.0, k2=0.0)

    known = {m: runner(m) for m in (0.0, 0.5, 0.7495, 1.2495)}
    # the old loop spun without simulating anything (measured now: 0.1 s)
    found = _ending(lambda: exact_capacity(p, guess_kg=1.2495, tolerance_kg=1e-3, run=runner, known=known))
    assert found.status == "found" and found.payload_kg <= 1.1 < found.upper_kg <= 1.1 + 1e-3
    assert found.scan_resolution_kg <= found.payload_kg / 5 + 1e-3


@pytest.mark.parametrize("guess_kg", [float("nan"), 0.0, -1.0])
def test_exact_search_survives_a_guess_that_is_not_a_payload(guess_kg):
    """A NaN or non-positive guess (the paper method's (1 + C) m_e can be either) still finds the capacity."""
    p = reduced_problem("case1", duration_s=0.2)

    def runner(m):
        return _run(m, [0.0, 0.0], [[m / 0.3, 0.0], [0.0, 0.0]], k1=1.0, k2=0.0)

    found = _ending(lambda: exact_capacity(p, guess_kg=guess_kg, tolerance_kg=1e-3, run=runner))
    assert found.status == "found" and found.payload_kg <= 0.3 < found.upper_kg


def _ending(search, seconds: float = 20.0):
    """``search()`` in a thread that must end within ``seconds`` (a search that loops for ever fails the test
    instead of hanging the suite); its result."""
    out = {}
    thread = threading.Thread(target=lambda: out.update(found=search()), daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), "the search does not end"
    return out["found"]


@pytest.mark.slow
def test_exact_capacity_brackets_the_feasibility_boundary_of_the_real_model():
    """The search's contract on a real closed loop: feasible at the result, infeasible just above."""
    from dlcc.simulation import simulate

    p = reduced_problem("case2", duration_s=3.25)
    found = exact_capacity(p, guess_kg=1.0)
    assert found.status == "found" and found.upper_kg - found.payload_kg <= 1e-3
    bound = p.case.dlcc.accuracy_bound_m
    assert verify(simulate(p, found.payload_kg), bound).feasible
    assert not verify(simulate(p, found.upper_kg), bound).feasible


@pytest.mark.parametrize("factor", [1.0, 3.0, 0.2])
def test_exact_search_started_near_a_guess_finds_the_same_capacity(factor):
    """Seeding the bracket (MuJoCo's search starts at the analytic DLCC) moves where it starts, not its result."""
    from dlcc.study import run_study

    p = reduced_problem("case1", duration_s=0.3)
    plain = run_study(p)
    seeded = run_study(p, exact_near_kg=factor * plain.exact.payload_kg, workers=1)
    tol = p.case.dlcc.search_tolerance_kg
    assert plain.exact.status == seeded.exact.status == "found"
    assert abs(seeded.exact.payload_kg - plain.exact.payload_kg) <= tol


def test_a_search_seeded_just_above_the_capacity_scans_once():
    """MuJoCo's search is seeded at the analytic capacity, which its own lies within ±1 % of. Its scan is spaced from
    the lower payload of the seeded pair, so a capacity just below the seed keeps the stated resolution with one
    scan; spaced from the seed, every gap of the scan was too wide for it and [0, capacity] was scanned again
    (four more runs, a second of `dlcc validate case1`)."""
    from dlcc.study import NEAR_SPREAD, run_study

    p = reduced_problem("case1", duration_s=0.3)
    capacity = run_study(p).exact.payload_kg
    seeded = run_study(p, exact_near_kg=(1.0 + 0.5 * NEAR_SPREAD) * capacity, workers=1).exact
    tol, scan = p.case.dlcc.search_tolerance_kg, p.case.dlcc.search_scan_points
    assert abs(seeded.payload_kg - capacity) <= tol
    own = seeded.evaluations[len(seeded.evaluations) - seeded.simulations:]  # not the study's runs before it
    below = [m for m, _ in own if m < (1.0 - NEAR_SPREAD) * capacity]
    assert len(below) <= scan, below  # the scan's points, once
    assert seeded.scan_resolution_kg <= seeded.payload_kg / (scan + 1) + tol


def test_a_seeded_study_without_checks_runs_no_verification_payloads():
    """Seeded (MuJoCo's search at the analytic capacity), the search spaces its scan from the seed, so the paper
    method's two verification payloads would be runs off its grid: a study without checks (the controller study's
    MuJoCo row reads the coefficients and the exact DLCC only) leaves them out, one with checks runs them."""
    from dlcc.simulation import simulate
    from dlcc.study import RunLabel, run_study

    p = reduced_problem("case1", duration_s=0.3)
    capacity = run_study(p, checks=False).exact.payload_kg
    runs = {}
    for checks in (False, True):
        payloads: list[float] = []
        runs[checks] = run_study(p, exact_near_kg=capacity, checks=checks, workers=1,
                                 simulator=lambda problem, m, out=payloads: out.append(m) or simulate(problem, m))
        c = runs[checks].coefficients
        verifications = {c.dlcc_as_printed_kg, c.dlcc_additional_kg}
        assert verifications.isdisjoint(payloads) is not checks, (checks, verifications, payloads)
        assert (RunLabel.PAPER_DLCC in runs[checks].runs) is checks
    assert abs(runs[False].exact.payload_kg - capacity) <= p.case.dlcc.search_tolerance_kg


def _batched_search(problem, runner, batch_size: int):
    """The exact search of ``runner``'s margins from a guess of 1 kg to 1e-3 kg, with ``batch_size`` workers; its
    result and the payloads of each batch it ran."""
    batches = []

    def batch(ms):
        batches.append(list(ms))
        return [runner(m) for m in ms]

    found = _ending(lambda: exact_capacity(problem, guess_kg=1.0, tolerance_kg=1e-3, run=lambda m: batch([m])[0],
                                           run_batch=batch, batch_size=batch_size))
    return found, batches


@pytest.mark.parametrize("shape", ["linear", "curved", "cliff"])
def test_exact_search_is_the_same_on_one_core_or_two_and_bisects_in_few_rounds(shape):
    """The bisection phase runs two payloads per round around the regula-falsi root. The capacity must not depend
    on the machine: one worker (the pairs run one after the other) or two give the same capacity. Smooth
    margins close the bracket in at most 4 rounds, on a curved one no more rounds than Brent's method (one payload
    at a time) takes evaluations; on a linear one Brent's secant step is exact and needs one. "cliff": the margin
    jumps to −1 above the capacity (a run that diverges), where interpolation predicts nothing and the midpoints
    must finish the job."""
    from scipy.optimize import brentq

    p = reduced_problem("case1", duration_s=0.2)
    capacity = 1.2345

    def usage(m):
        if shape == "linear":
            return m / capacity
        if shape == "curved":
            return 0.3 * m / capacity + 0.7 * (m / capacity) ** 3
        return 0.5 * m / capacity if m <= capacity else 2.0

    def runner(m):
        return _run(m, [0.0, 0.0], [[usage(m), 0.0], [0.0, 0.0]], k1=1.0, k2=0.0)

    one, batches_one = _batched_search(p, runner, 1)
    two, batches_two = _batched_search(p, runner, 2)
    assert one.evaluations == two.evaluations and (one.payload_kg, one.upper_kg) == (two.payload_kg, two.upper_kg)
    assert one.status == "found"
    # what each ran is counted: on two cores a batch's payloads above its first failure run and are dropped
    assert sum(map(len, batches_one)) == one.simulations and one.unused_simulations == 0
    assert sum(map(len, batches_two)) == two.simulations + two.unused_simulations
    if shape == "cliff":  # its midpoints' batches run a payload above their failure (measured 2)
        assert two.unused_simulations > 0
    assert one.payload_kg <= capacity < one.upper_kg and one.upper_kg - one.payload_kg <= 1e-3
    scan_end = next(i for i, b in enumerate(batches_two) if any(m > capacity for m in b)) + 1
    rounds = len(batches_two) - scan_end
    if shape != "cliff":
        assert rounds <= 4, batches_two
    if shape == "curved":  # as many rounds (wall time on two cores) as Brent takes evaluations one by one
        brent = {"n": 0}

        def margin(m):
            brent["n"] += 1
            return verify(runner(m), 1.0).margin

        lo, hi = max(m for b in batches_two[:scan_end] for m in b if m <= capacity), min(
            m for b in batches_two[:scan_end] for m in b if m > capacity)
        brentq(margin, lo, hi, xtol=5e-4)
        assert rounds <= brent["n"] - 2  # brentq's first two evaluations are the bracket's ends, already known
    if shape == "cliff":
        assert rounds <= 12, batches_two  # bisection from a 0.2 kg bracket to 1e-3 kg: 8 halvings


def test_a_seeded_search_does_not_interpolate_through_a_payload_beyond_a_kink_of_the_margin():
    """MuJoCo's search is seeded at ±1 % of the analytic capacity, and its other payloads are the scan's, the nearest
    at about 0.8 of it. Here the torque usage steepens fivefold at 0.97 of the capacity (another peak binds above
    it; on case 2's MuJoCo margin under ``fe_feedforward_pd`` the slope near the root is 5.5 times the slope between
    the scan's last payload and the seeded pair) and is linear on either side. Through the scan's payload the
    inverse quadratic interpolation misses the root and the bracket took three rounds of two payloads; the secant
    of the seeded pair is exact on the linear piece that holds the root, and the bracket closes in two, as on a
    linear margin."""
    p = reduced_problem("case1", duration_s=0.2)
    capacity, kink = 1.2345, 0.97 * 1.2345
    slope_below = 1.0 / (kink + 5.0 * (capacity - kink))

    def usage(m):
        return slope_below * (m if m <= kink else kink + 5.0 * (m - kink))

    def runner(m):
        return _run(m, [0.0, 0.0], [[usage(m), 0.0], [0.0, 0.0]], k1=1.0, k2=0.0)

    seed = 1.003 * capacity
    near = (0.99 * seed, 1.01 * seed)
    known = {m: runner(m) for m in (0.0, *near)}
    batches = []

    def batch(ms):
        batches.append(list(ms))
        return [runner(m) for m in ms]

    found = _ending(lambda: exact_capacity(p, guess_kg=near[0], tolerance_kg=1e-3, run=lambda m: batch([m])[0],
                                           known=known, run_batch=batch, batch_size=2))
    assert found.status == "found"
    assert found.payload_kg <= capacity < found.upper_kg and found.upper_kg - found.payload_kg <= 1e-3
    scan, rounds = batches[0], batches[1:]
    assert max(scan) < kink < near[0]  # the scan's payloads lie below the kink, the seeded pair above it
    assert len(rounds) <= 2, batches


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # the 0/0 made on purpose
def test_a_run_with_a_non_finite_margin_counts_as_infeasible_and_the_search_ends():
    """A completed run whose torque usage is NaN (U± = 0 gives 0/0) must not pass as feasible, nor leave the
    bisection waiting for a margin that moves no bracket end (that once spun for ever)."""
    p = reduced_problem("case1", duration_s=0.2)
    bad = _run(1.3, [0.0, 0.0], [[0.0, 0.0], [0.0, 0.0]], k1=0.0, k2=0.0)
    v = verify(bad, 1.0)
    assert not v.feasible and v.margin == -1.0

    def runner(m):
        if 1.2 < m < 1.4:  # a window of non-finite margins just above the boundary
            return _run(m, [0.0, 0.0], [[0.0, 0.0], [0.0, 0.0]], k1=0.0, k2=0.0)
        return _run(m, [0.0, 0.0], [[m / 1.25, 0.0], [0.0, 0.0]], k1=1.0, k2=0.0)

    found = _ending(lambda: exact_capacity(p, guess_kg=1.0, tolerance_kg=1e-3, run=runner))
    assert found.status == "found" and found.payload_kg <= 1.2 < found.upper_kg <= 1.2 + 1e-3


def test_a_study_whose_load_coefficient_is_negative_does_not_run_the_no_load_case_again():
    """C ≤ −1 clips both verification payloads, C m_e and (1 + C) m_e, to 0 kg: the no-load run is reused, not
    simulated again (half
    the cost of the designs infeasible without load in a reading search). The reuse is exact: the simulation is
    deterministic, so a second run at 0 kg would give the same result."""
    from dlcc.simulation import simulate
    from dlcc.study import RunLabel, run_study

    p = reduced_problem("case3", duration_s=0.3)  # the motors cannot follow case 3's path: C ≪ −1 at once
    payloads: list[float] = []
    study = run_study(p, exact=True, simulator=lambda problem, m: payloads.append(m) or simulate(problem, m),
                      workers=1)
    assert study.coefficients.coefficient <= -1.0 and study.status == "infeasible_without_load"
    assert sorted(payloads) == [0.0, p.case.dlcc.initial_payload_kg]  # the exact search reads 0 kg back too
    assert study.runs[RunLabel.PAPER_DLCC] is study.runs[RunLabel.NO_LOAD]
    assert study.runs[RunLabel.PAPER_DLCC_ADDITIONAL] is study.runs[RunLabel.NO_LOAD]
    again = simulate(p, 0.0)
    np.testing.assert_array_equal(again.torque_nm, study.runs[RunLabel.NO_LOAD].torque_nm)


def test_a_study_without_the_exact_search_says_the_arm_is_infeasible_without_load_and_so_does_its_summary():
    """The no-load run of case 3 already exceeds its motors: that is the study's status with or without the exact
    search (it once said infeasible_initial_load without it, and its summary that the initial load violated)."""
    from dlcc.report import result_dict, summary_table
    from dlcc.study import run_study

    study = run_study(reduced_problem("case3", duration_s=0.3), exact=False)
    assert not study.verification.feasible and study.coefficients.coefficient < 0.0
    assert study.status == "infeasible_without_load"
    text = summary_table(result_dict(study))
    assert "the arm violates a constraint without any payload" in text and "the initial load already" not in text


def test_a_search_stopped_by_its_limit_is_a_lower_bound_that_no_constraint_binds():
    """Feasible up to ``search_max_kg``: the summary says "≥" and that the limit, not a constraint, set the figure
    (it named the closest constraint as the binding one), and the scan's resolution is stated (it was nan)."""
    from dlcc.capacity import SearchStatus
    from dlcc.report import result_dict, summary_table
    from dlcc.study import run_study

    study = run_study(reduced_problem("case1", duration_s=0.3, dlcc={"search_max_kg": 0.01}))
    exact = study.exact
    assert exact.status == SearchStatus.NOT_BRACKETED and exact.payload_kg == 0.01 and exact.binding is not None
    assert min(g for m, g in exact.evaluations if m <= 0.01) >= 0.0  # every payload up to the limit is feasible
    assert 0.0 < exact.scan_resolution_kg <= 0.01 / 5 + 1e-3  # the spacing limit / (scan points + 1), + tolerance
    text = summary_table(result_dict(study))
    assert "≥ 0.01 kg (not_bracketed: feasible up to the search limit, [dlcc] search_max_kg" in text
    assert "binding (exact)" in text and "none below the search limit (closest there: torque" in text


def test_a_capacity_ended_by_a_diverging_run_says_so_and_so_do_its_verifications():
    """Motors and accuracy bound out of reach: the paper method's payloads diverge, and so does the run just above
    the exact capacity. The summary said "peak deviation nan m, torque usage " and "binding (exact) -"."""
    import copy

    from dlcc.capacity import ExactCapacity
    from dlcc.case import parse_case
    from dlcc.problem import build_problem
    from dlcc.report import result_dict, summary_table
    from dlcc.study import run_study
    from tests.cases import case_dict

    data = copy.deepcopy(case_dict("case1"))
    data["path"]["duration_s"] = 0.3
    data["dlcc"]["accuracy_bound_m"] = 1e9
    for link in data["links"]:
        link["motor"]["stall_torque_nm"] = 1e30
    study = run_study(build_problem(parse_case(data)))
    assert study.exact.binding is None and "diverged at t = " in study.exact.upper_failure
    assert ExactCapacity.from_dict(study.exact.to_dict()) == study.exact
    text = summary_table(result_dict(study))
    assert "INFEASIBLE: the run did not complete: the internal (flexural) dynamics diverged at t = " in text
    assert f"none: the run at {study.exact.upper_kg:.4g} kg did not complete: the internal (flexural)" in text
    assert "nan" not in text


@pytest.mark.parametrize("shape", ["linear", "curved"])
def test_a_search_whose_infeasible_runs_stop_after_their_first_violation_is_the_search_of_whole_runs(shape):
    """The analytic search's infeasible runs stop at the end of their first violation, whose depth is their
    margin (the whole run's is at most that). Where the first violation is the deepest, as on these one-peak
    margins, the search is the one on whole runs: the same evaluations and capacity, on one core or two. A stopped
    run is judged on the instants it has."""
    import dataclasses

    from dlcc.simulation import RunStatus

    p = reduced_problem("case1", duration_s=0.2)
    capacity = 1.2345

    def usage(m):
        return m / capacity if shape == "linear" else 0.3 * m / capacity + 0.7 * (m / capacity) ** 3

    def whole(m):  # the usage peaks at the second instant, and is lower after it
        return _run(m, [0.0, 0.0, 0.0], [[0.5 * usage(m), 0.0], [usage(m), 0.0], [0.2, 0.0]], k1=1.0, k2=0.0)

    def runner(m):
        run = whole(m)
        if usage(m) <= 1.0:
            return run
        return dataclasses.replace(run, status=RunStatus.STOPPED_INFEASIBLE, **{  # up to the end of the violation
            f.name: getattr(run, f.name)[:2] for f in dataclasses.fields(run) if f.name in SAMPLED_FIELDS})

    v = verify(runner(2.0), 1.0)
    assert not v.feasible and v.status == RunStatus.STOPPED_INFEASIBLE and v.binding.joint == 1
    assert v.margin == pytest.approx(1.0 - usage(2.0))
    one, _ = _batched_search(p, runner, 1)
    two, _ = _batched_search(p, runner, 2)
    reference, _ = _batched_search(p, whole, 2)
    assert one.evaluations == two.evaluations == reference.evaluations
    assert (one.payload_kg, one.upper_kg) == (two.payload_kg, two.upper_kg) == (reference.payload_kg,
                                                                               reference.upper_kg)
    assert one.status == "found" and one.payload_kg <= capacity < one.upper_kg


def test_a_runs_motor_bounds_are_eq_14_at_its_joint_rates():
    """U± = ±k1 − k2 θ̇ of each joint's own motor (eq. 14), on a run's simulated joint rates."""
    from dlcc.case import parse_case
    from dlcc.problem import build_problem
    from dlcc.simulation import simulate
    from tests.cases import case_dict

    data = case_dict("case1")
    data["path"]["duration_s"] = 0.3
    data["links"][1]["motor"] = {"stall_torque_nm": 120.0, "speed_coefficient_nm_s_rad": 7.0}
    p = build_problem(parse_case(data))
    run = simulate(p, 0.5)
    rate = run.qd[:, p.arm.theta_index]
    k1, k2 = np.array([160.0, 120.0]), np.array([10.0, 7.0])  # the case file's motors of joints 1 and 2
    np.testing.assert_allclose(run.upper_bound_nm, k1 - k2 * rate, rtol=1e-15, atol=0.0)
    np.testing.assert_allclose(run.lower_bound_nm, -k1 - k2 * rate, rtol=1e-15, atol=0.0)
    assert np.ptp(rate, axis=0).min() > 0.3  # the joints do turn (measured 0.47 rad/s): the rate term is seen
