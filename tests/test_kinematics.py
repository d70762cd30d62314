"""Rigid inverse kinematics, paths and the reference interpolation."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from dlcc.case import parse_case
from dlcc.errors import SingularConfigurationError, UnreachablePathError
from dlcc.interpolation import hermite5
from dlcc.problem import build_problem
from fem_model.inverse_kinematics import two_link_forward, two_link_ik
from fem_model.paths import (
    Arc,
    Components,
    Constant,
    PlanarSum,
    Polynomial,
    ScalarSum,
    Segment,
    Sinusoid,
    SpeedProfile,
)
from tests.cases import case_dict, reduced_problem


def test_ik_round_trips_and_derivatives_match_finite_differences(case1_problem):
    p = case1_problem
    lengths = [lk.length_m for lk in p.case.links]
    rel = p.desired_tip_m - p.base_ref[:, :2]
    np.testing.assert_allclose(two_link_forward(p.joint_ref[:, 0], *lengths), rel, atol=1e-12)
    dt = p.t_s[1] - p.t_s[0]
    rate_fd = np.gradient(p.joint_ref[:, 0], dt, axis=0)
    acc_fd = np.gradient(p.joint_ref[:, 1], dt, axis=0)
    # central differences on the 0.5 ms grid: O(dt²) ≈ 1e-5 of the peak for the 2 Hz path (measured 7.2e-6 for the
    # rate, 8.5e-6 for the acceleration); 5e-5 of it is ~6x that, and a rate 0.1 % off is 20 times the bound
    np.testing.assert_allclose(rate_fd[1:-1], p.joint_ref[1:-1, 1], atol=5e-5 * np.abs(p.joint_ref[:, 1]).max())
    np.testing.assert_allclose(acc_fd[1:-1], p.joint_ref[1:-1, 2], atol=5e-5 * np.abs(p.joint_ref[:, 2]).max())


def test_elbow_branches_reach_the_same_point():
    rel = (1.3, 0.6, 0.2, -0.1, 0.0, 0.3)
    up, down = two_link_ik(rel, 1.0, 0.8, -1.0), two_link_ik(rel, 1.0, 0.8, 1.0)
    assert up[0, 1] < 0 < down[0, 1]
    for th in (up, down):
        np.testing.assert_allclose(two_link_forward(th[0], 1.0, 0.8), rel[:2], atol=1e-14)


def test_unreachable_point_names_time_and_point():
    with pytest.raises(UnreachablePathError, match=r"t = 0\.25 s.*\(3, 0\) m.*reachable range \[0\.2, 1\.8\]"):
        two_link_ik((3.0, 0.0, 0, 0, 0, 0), 1.0, 0.8, 1.0, t=0.25, point=(3.0, 0.0))


def test_singular_configuration_is_reported():
    with pytest.raises(SingularConfigurationError, match="fully stretched"):
        two_link_ik((1.8, 0.0, 0, 0, 0, 0), 1.0, 0.8, 1.0, t=1.0, point=(1.8, 0.0))
    with pytest.raises(SingularConfigurationError):  # a NaN point: never NaN angles
        two_link_ik((np.nan, 0.5, 0, 0, 0, 0), 1.0, 0.8, 1.0, t=1.0)


def test_a_point_on_the_boundary_of_the_reach_is_the_singular_stretched_arm_not_out_of_reach():
    """x = √(2.4² − 0.3²), y = 0.3 is 2.4 m from the base of a 1.2 + 1.2 m arm, a rounding beyond it in floating
    point: that was reported as out of reach with a range [0, 2.4] m that holds it."""
    x = np.sqrt(2.4**2 - 0.3**2)
    with pytest.raises(SingularConfigurationError, match="fully stretched"):
        two_link_ik((x, 0.3, 0, 0, 0, 0), 1.2, 1.2, 1.0, t=0.5, point=(x, 0.3))


def test_unreachable_path_is_caught_when_the_problem_is_built():
    data = case_dict("case1")
    data["path"]["end_effector"]["x"]["coefficients"][0] = 2.6  # reach is 2.4 m
    with pytest.raises(UnreachablePathError, match=r"out of reach at t = 0 s, desired point \(2\.6, 0\) m"):
        build_problem(parse_case(data))


def test_trapezoidal_profile_and_arc_derivatives():
    prof = SpeedProfile("trapezoidal", 2.0, 4.0, 0.25)
    s_end = prof.at(4.0)[0]
    assert s_end == pytest.approx(2.0)
    assert prof.at(2.0)[1] == pytest.approx(2.0 / 3.0)  # v_max = D / (T (1 − f))
    arc = Arc((1.0, 1.0), 0.5, -np.pi / 2, -1.0, SpeedProfile("quintic", np.pi, 2.0))
    t = np.linspace(0.01, 1.99, 50)
    p, v, a = arc.sample(t)
    np.testing.assert_allclose(np.hypot(*(p - 1.0).T), 0.5, atol=1e-14)
    h = 1e-6
    pp, _, _ = arc.sample(t + h)
    pm, _, _ = arc.sample(t - h)
    np.testing.assert_allclose((pp - pm) / (2 * h), v, atol=1e-7)
    vp = arc.sample(t + h)[1]
    vm = arc.sample(t - h)[1]
    np.testing.assert_allclose((vp - vm) / (2 * h), a, atol=1e-6)
    assert arc.at(0.5)[0] < 1.0  # clockwise from the bottom goes left first


PROFILES = [SpeedProfile("trapezoidal", 2.0, 4.0, 0.25, start_s=0.5), SpeedProfile("quintic", 1.5, 3.0),
            SpeedProfile("constant_acceleration", 0.8, 2.0, start_s=0.2)]
SCALARS = [Constant(0.3), Polynomial((0.1, -0.4, 0.25, 0.05)), Sinusoid(0.2, 1.5, 0.3, 0.1),
           ScalarSum((Polynomial((0.0, 1.0)), Sinusoid(0.1, 2.0)))] + PROFILES


@pytest.mark.parametrize("f", SCALARS, ids=lambda f: type(f).__name__ + getattr(f, "kind", ""))
def test_every_scalar_function_has_its_analytic_derivatives(f):
    """ḟ and f̈ against central differences of f and ḟ (h = 1e-6 s: error ~ h² f‴ ≈ 1e-11, rounding ~ 1e-10 /
    h ≈ 1e-10), away from the breakpoints where f̈ jumps; and :meth:`at` is the array evaluation at one time."""
    t = np.linspace(-0.3, 4.6, 397)
    t = t[np.min(np.abs(t[:, None] - np.array([*f.breakpoints(), 1e9])[None, :]), axis=1) > 1e-3]
    h = 1e-6
    v, vp, vm = f.at_times(t), f.at_times(t + h), f.at_times(t - h)
    np.testing.assert_allclose((vp[0] - vm[0]) / (2 * h), v[1], atol=1e-7)
    np.testing.assert_allclose((vp[1] - vm[1]) / (2 * h), v[2], atol=1e-6)


def test_profiles_on_arrays_are_the_scalar_formulas_to_the_bit():
    """The array evaluation gives what the formulas give on Python floats (the C library's pow), so a case's
    reference does not depend on how it is sampled; a NaN time gives NaN, never a silent rest."""
    quintic, trapezoid = PROFILES[1], PROFILES[0]
    t = np.linspace(0.01, 2.99, 301)
    d, big_t = quintic.distance_m, quintic.duration_s
    scalar = [d * (10 * (x / big_t) ** 3 - 15 * (x / big_t) ** 4 + 6 * (x / big_t) ** 5) for x in t.tolist()]
    assert quintic.at_times(t)[0].tolist() == scalar
    ta = trapezoid.accel_fraction * trapezoid.duration_s
    acc = trapezoid.distance_m / (trapezoid.duration_s - ta) / ta
    early = np.linspace(0.51, 0.5 + ta - 0.01, 50)
    assert trapezoid.at_times(early)[0].tolist() == [0.5 * acc * (x - 0.5) * (x - 0.5) for x in early.tolist()]
    for prof in PROFILES:
        assert np.isnan(prof.at_times(np.array([np.nan]))[0, 0])


def test_speed_profiles_rest_before_the_start_and_arrive():
    for prof in PROFILES:
        before = prof.at_times(np.array([prof.start_s - 0.1, prof.start_s]))
        np.testing.assert_array_equal(before, 0.0)
    for prof in PROFILES[:2]:  # rest to rest: at D and at rest from T on
        after = prof.at_times(np.array([prof.start_s + prof.duration_s, prof.start_s + prof.duration_s + 1.0]))
        np.testing.assert_allclose(after, [[prof.distance_m] * 2, [0.0] * 2, [0.0] * 2], atol=1e-12)
    const = PROFILES[2]  # s = D (t/T)²: at D at T, and accelerating on
    assert const.at(const.start_s + const.duration_s)[0] == pytest.approx(const.distance_m, rel=1e-14)


@pytest.mark.parametrize("path", [
    Segment((0.2, 0.1), (1.0, -0.5), PROFILES[0]),
    Arc((1.0, 1.0), 0.5, -np.pi / 2, -1.0, PROFILES[1]),
    Components(SCALARS[1], SCALARS[2]),
    PlanarSum((Segment((0.0, 0.0), (0.5, 0.5), PROFILES[1]), Components(Constant(0.1), SCALARS[3]))),
], ids=lambda p: type(p).__name__)
def test_every_planar_path_has_its_analytic_derivatives(path):
    t = np.linspace(0.01, 3.99, 211)
    t = t[np.min(np.abs(t[:, None] - np.array([*path.breakpoints(), 1e9])[None, :]), axis=1) > 1e-3]
    h = 1e-6
    v, vp, vm = path.at_times(t), path.at_times(t + h), path.at_times(t - h)
    np.testing.assert_allclose((vp[:2] - vm[:2]) / (2 * h), v[2:4], atol=1e-7)
    np.testing.assert_allclose((vp[2:4] - vm[2:4]) / (2 * h), v[4:6], atol=1e-6)
    p, vel, acc = path.sample(t)
    np.testing.assert_array_equal(np.concatenate([p, vel, acc], axis=1), v.T)


def test_the_first_unreachable_sample_is_the_one_reported():
    """A path inside the workspace, then out of it from t = 1.5 s: the error names the first time out of reach."""
    from fem_model.inverse_kinematics import TwoLinkReference

    base = Components(Constant(0.0), Constant(0.0))
    tip = Components(Polynomial((1.0, 0.5)), Constant(0.3))  # |r| = 1.8 m at x ≈ 1.775 m, t ≈ 1.55 s
    ref = TwoLinkReference(base, tip, 1.0, 0.8, -1.0)
    ref.sample(np.linspace(0.0, 1.0, 11))
    with pytest.raises(UnreachablePathError, match=r"t = 1\.6 s, desired point \(1\.8, 0\.3\) m"):
        ref.sample(np.linspace(0.0, 3.0, 31))


def test_reference_interpolation_matches_the_analytic_reference():
    """The integrator's quintic Hermite reference vs direct evaluation between samples."""
    p = reduced_problem("case2", duration_s=3.25)  # trapezoidal profile: breakpoints inside
    rng = np.random.default_rng(0)
    out = np.empty((3, 4))
    worst = np.zeros(3)
    for seg in p.segments:
        for t in rng.uniform(seg.t_start_s, seg.t_end_s, 200):
            hermite5(t, seg.t_nodes_s, seg.value, seg.rate, seg.accel, out)
            base = p.base_path.at(t)
            ref = p.reference.at(t)
            exact = np.array([[base[0], base[1], *ref[0]], [base[2], base[3], *ref[1]],
                              [base[4], base[5], *ref[2]]])
            worst = np.maximum(worst, np.abs(out - exact).max(axis=1))
    assert worst[0] < 1e-12 and worst[1] < 1e-10 and worst[2] < 1e-7


def test_the_sample_interval_is_the_binary_search_s():
    """:func:`dlcc.interpolation.sample_interval` against numpy's searchsorted on a segment's nodes: uniform inside,
    ends off the grid, at the nodes themselves, between them and outside."""
    from numba import njit

    from dlcc.interpolation import sample_interval

    interval = njit(lambda nodes, t: sample_interval(nodes, t))
    nodes = np.concatenate([[0.10002], np.arange(0.1005, 0.35, 5e-4), [0.35 - 1e-9]])
    rng = np.random.default_rng(1)
    times = np.concatenate([nodes, np.nextafter(nodes, 1.0), np.nextafter(nodes, -1.0), rng.uniform(0.09, 0.36, 500)])
    want = np.clip(np.searchsorted(nodes, times) - 1, 0, len(nodes) - 2)
    assert [interval(nodes, t) for t in times] == want.tolist()
    assert interval(nodes[:2], 0.2) == 0 and interval(nodes, np.nan) == 0
    assert interval(nodes, np.inf) == len(nodes) - 2 and interval(nodes, -np.inf) == 0 and interval(nodes, 1e300) == \
        len(nodes) - 2


def test_reference_rows_are_the_kernels_reference_at_the_output_samples():
    """One layout: the Python rows and the compiled interpolation agree on the grid (the samples are its nodes)."""
    from dlcc.interpolation import reference_at

    p = reduced_problem("case1", duration_s=0.3)
    rows = p.reference_rows()
    assert rows.shape == (len(p.t_s), 6 + 3 * p.arm.n_links)
    for seg in p.segments:
        inside = (p.t_s > seg.t_start_s) & (p.t_s < seg.t_end_s)
        out = np.empty((int(inside.sum()), rows.shape[1]))
        reference_at(p.t_s[inside], seg, out)
        np.testing.assert_allclose(out, rows[inside], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(p.reference_rows(5), rows[:5])


def test_problems_that_move_alike_share_their_sampled_motion_and_keep_their_own_arrays(monkeypatch):
    """Designs that differ in their motors, masses or stiffness but not in their path reuse the path's inverse
    kinematics (dlcc.problem._sampled_motion); the problem is the one built afresh to the bit, its arrays its own
    and writable (the compiled kernels take writable arrays), and another link length samples the path again."""
    import dlcc.problem as problem_module

    data = case_dict("case3")
    data["path"]["duration_s"] = 0.4
    problem_module._sampled_motions.clear()
    fresh = build_problem(parse_case(data))
    stiffer = case_dict("case3")
    stiffer["path"]["duration_s"] = 0.4
    for link in stiffer["links"]:
        link["area_moment_m4"] *= 3.0
        link["motor"]["stall_torque_nm"] *= 2.0
    calls = []
    original = problem_module.sample_reference

    def counted(*args):
        calls.append(len(args[2]))
        return original(*args)

    monkeypatch.setattr(problem_module, "sample_reference", counted)
    again = build_problem(parse_case(data))
    alike = build_problem(parse_case(stiffer))
    assert max(calls, default=0) <= 2  # the segments' one-sided end samples only, never the grid
    longer = copy.deepcopy(stiffer)
    longer["links"][1]["length_m"] = 1.25
    build_problem(parse_case(longer))
    assert max(calls) == len(fresh.t_s)  # another arm: the grid sampled again
    assert len(problem_module._sampled_motions) == 2
    monkeypatch.setattr(problem_module, "SAMPLED_MOTIONS_BYTES", 1)  # a byte budget below one motion's arrays
    longer["links"][1]["length_m"] = 1.3
    build_problem(parse_case(longer))
    assert len(problem_module._sampled_motions) == 1  # the newest is kept, whatever the budget
    for built in (again, alike):
        for name in ("t_s", "base_ref", "joint_ref", "desired_tip_m"):
            np.testing.assert_array_equal(getattr(built, name), getattr(fresh, name))
            assert getattr(built, name).flags.writeable and not np.shares_memory(getattr(built, name),
                                                                                 getattr(fresh, name))
        for seg, ref in zip(built.segments, fresh.segments, strict=True):
            for a, b in zip(seg[2:], ref[2:], strict=True):
                np.testing.assert_array_equal(a, b)
                assert a.flags.writeable
