"""Rigid inverse kinematics, paths and the reference interpolation."""

from __future__ import annotations

import numpy as np
import pytest

from dlcc.case import parse_case
from dlcc.errors import SingularConfigurationError, UnreachablePathError
from dlcc.integrator import hermite5
from dlcc.problem import build_problem
from fem_model.inverse_kinematics import two_link_forward, two_link_ik
from fem_model.paths import Arc, SpeedProfile
from tests.cases import case_dict, reduced_problem


def test_ik_round_trips_and_derivatives_match_finite_differences(case1_problem):
    p = case1_problem
    lengths = [lk.length_m for lk in p.case.links]
    rel = p.desired_tip_m - p.base_ref[:, :2]
    np.testing.assert_allclose(two_link_forward(p.joint_ref[:, 0], *lengths), rel, atol=1e-12)
    dt = p.t_s[1] - p.t_s[0]
    rate_fd = np.gradient(p.joint_ref[:, 0], dt, axis=0)
    acc_fd = np.gradient(p.joint_ref[:, 1], dt, axis=0)
    # central differences on the 0.5 ms grid: O(dt²) ≈ 1e-5 relative for the 2 Hz path
    np.testing.assert_allclose(rate_fd[1:-1], p.joint_ref[1:-1, 1], atol=2e-3 * np.abs(p.joint_ref[:, 1]).max())
    np.testing.assert_allclose(acc_fd[1:-1], p.joint_ref[1:-1, 2], atol=2e-3 * np.abs(p.joint_ref[:, 2]).max())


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


def test_reference_rows_are_the_kernels_reference_at_the_output_samples():
    """One layout: the Python rows and the compiled interpolation agree on the grid (the samples are its nodes)."""
    from dlcc.integrator import reference_at

    p = reduced_problem("case1", duration_s=0.3)
    rows = p.reference_rows()
    assert rows.shape == (len(p.t_s), 6 + 3 * p.arm.n_links)
    for seg in p.segments:
        inside = (p.t_s > seg.t_start_s) & (p.t_s < seg.t_end_s)
        out = np.empty((int(inside.sum()), rows.shape[1]))
        reference_at(p.t_s[inside], seg, out)
        np.testing.assert_allclose(out, rows[inside], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(p.reference_rows(5), rows[:5])
