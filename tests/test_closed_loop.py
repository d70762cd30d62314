"""Closed-loop simulation: tracking, the rigid limit, the integrator, divergence."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dlcc.case import parse_case
from dlcc.control import closed_loop_step
from dlcc.controllers import control_law
from dlcc.problem import build_problem
from dlcc.simulation import simulate
from tests.cases import case_dict, reduced_problem


def test_joint_angles_follow_the_reference_exactly(case1_problem):
    """Eq. 11 with zero initial error: θ − θ_d stays at integration round-off."""
    run = simulate(case1_problem, 0.5)
    err = run.q[:, case1_problem.arm.theta_index] - case1_problem.joint_ref[:, 0]
    assert run.completed and np.abs(err).max() < 1e-7
    assert run.peak_deviation_m > 1e-3  # the links do flex: the tip leaves the path


@pytest.mark.slow  # scipy integrates the same loop in Python at rtol 1e-11: 15-50 s
@pytest.mark.parametrize("method", ["dop853", "dopri5"])
def test_compiled_integrator_agrees_with_scipy_dop853(method):
    p = reduced_problem("case1", duration_s=0.3, simulation={"method": method, "rtol": 1e-9, "atol": 1e-11})
    run = simulate(p, 0.5)
    plant = p.arm_with_payload(0.5)
    n = plant.n_q
    from dlcc.control import make_work

    work = make_work(n)
    ref = np.empty(12)
    law = control_law(p, plant, 0.5)

    def rhs(t, y):
        ref[:6] = p.base_path.at(t)
        ref[6:] = p.reference.at(t).ravel()
        return closed_loop_step(t, ref, y, law, plant.arrays, plant.arrays.payload, work)[0]

    sol = solve_ivp(rhs, (0, 0.3), np.concatenate([run.q[0, 2:], run.qd[0, 2:]]),
                    method="DOP853", t_eval=p.t_s, rtol=1e-11, atol=1e-13)
    # either method at rtol 1e-9 vs scipy's DOP853 at 1e-11: the states agree to the looser tolerance
    # (q ~ 1 rad and 1e-2 m; on the output grid, so the output interpolation is checked too)
    np.testing.assert_allclose(run.q[:, 2:], sol.y[: n - 2].T, atol=1e-9)
    np.testing.assert_allclose(run.qd[:, 2:], sol.y[n - 2:].T, atol=1e-6)
    if method == "dop853":  # same tableau and error norm as scipy's; the step grows by the largest error of the
        # last three accepted steps, not of the last alone (scipy's): fewer evaluations at the same accuracy.
        # scipy's count without output times, whose dense output costs it three evaluations a step
        same = solve_ivp(rhs, (0, 0.3), sol.y[:, 0], method="DOP853", rtol=1e-9, atol=1e-11)
        assert run.n_rhs < 0.9 * same.nfev  # 16,513 against 19,538 (with scipy's step control: 19,525)
        same_out = solve_ivp(rhs, (0, 0.3), sol.y[:, 0], method="DOP853", t_eval=p.t_s, rtol=1e-9, atol=1e-11)
        ours = np.hstack([run.q[:, 2:], run.qd[:, 2:]]).T
        scale = np.abs(sol.y).max(axis=1)[:, None]
        err_ours, err_scipy = (np.abs(ours - sol.y) / scale).max(), (np.abs(same_out.y - sol.y) / scale).max()
        assert err_ours < 1.5 * err_scipy  # 4.3e-7 against 3.7e-7 relative (the global error's scatter)


def _oscillator_state(t, amp, omega, phase, m):
    """[q, q̇] blocks of m coordinates q = amp sin(ω t + φ), and their rate [q̇, q̈]."""
    arg = omega * t + phase
    q, v, a = amp * np.sin(arg), amp * omega * np.cos(arg), -amp * omega**2 * np.sin(arg)
    y = np.concatenate([np.concatenate([q[i:i + m], v[i:i + m]]) for i in range(0, len(q), m)])
    rate = np.concatenate([np.concatenate([v[i:i + m], a[i:i + m]]) for i in range(0, len(q), m)])
    return y, rate


def test_dop853_output_times_interpolate_within_the_quintic_hermite_bound():
    """:func:`dlcc.interpolation.hermite_outputs` on two blocks [q, q̇] (mode 2's layout) of sinusoids, slow and as
    fast as the stiffest mode of a reduced mesh (3 kHz). Hermite's remainder bounds q's error by
    h⁶ max|q⁽⁶⁾| max|s³(1 − s)³| / 6! = h⁶ A ω⁶ / 46080 (plus rounding of terms of size A); q̇'s error is
    O(h⁵): halving the step divides it by about 32. Output times after the step are left alone."""
    from dlcc.interpolation import hermite_outputs

    m = 2
    amp, omega, phase = np.array([1e-2, 0.7, 3e-3, 1.2]), np.array([2 * np.pi * 3000, 5.0, 3700.0, 40.0]), \
        np.array([0.3, 1.1, -0.4, 2.0])
    fast = [0, 4]  # positions of the fast q in the state (the first coordinate of each block)
    v_errors = []
    for h in (2e-5, 1e-5):
        t0 = 0.2
        t_out = t0 + h * np.array([0.1, 0.37, 0.5, 0.93, 1.0, 1.3])
        y0, r0 = _oscillator_state(0.0, amp, omega, phase, m)  # the sinusoids' time from t0: no rounding of ω t0
        y1, r1 = _oscillator_state(h, amp, omega, phase, m)
        y_out = np.full((6, 8), np.nan)
        assert hermite_outputs(y0, y1, r0, r1, t0, t0 + h, t_out, 1, y_out, m) == 5  # from output 1 on
        assert np.isnan(y_out[[0, 5]]).all()
        exact = np.array([_oscillator_state(t - t0, amp, omega, phase, m)[0] for t in t_out[1:5]])
        q_pos = [0, 1, 4, 5]
        bound = h**6 * amp * omega**6 / 46080 + 1e-14 * amp  # and rounding of a sum of terms of size A
        assert np.all(np.abs(y_out[1:5, q_pos] - exact[:, q_pos]) <= bound)
        v_errors.append(np.abs(y_out[1:5, [2, 6]] - exact[:, [2, 6]]).max(axis=0))
        assert np.all(np.abs(y_out[1:5, fast] - exact[:, fast]).max(axis=0) > 0.3 * bound[[0, 2]])  # and sharp
    assert np.all((v_errors[0] / v_errors[1] > 25) & (v_errors[0] / v_errors[1] < 40))


def _rigid_two_link_torque(m1, m2, l1, l2, payload, th, thd, thdd, base_acc):
    """Closed-form inverse dynamics of two uniform rigid rods with a tip mass on an accelerating base.

    Link i: mass m_i, centre at l_i/2, inertia m_i l_i²/12 about it. The base acceleration
    acts like a gravity field −a_b on every mass.
    """
    c2, s2 = np.cos(th[1]), np.sin(th[1])
    i1, i2 = m1 * l1**2 / 12, m2 * l2**2 / 12
    r2 = l2 / 2
    m11 = i1 + m1 * (l1 / 2) ** 2 + i2 + m2 * (l1**2 + r2**2 + 2 * l1 * r2 * c2) \
        + payload * (l1**2 + l2**2 + 2 * l1 * l2 * c2)
    m12 = i2 + m2 * (r2**2 + l1 * r2 * c2) + payload * (l2**2 + l1 * l2 * c2)
    m22 = i2 + m2 * r2**2 + payload * l2**2
    hh = -(m2 * l1 * r2 + payload * l1 * l2) * s2
    tau = np.array([m11 * thdd[0] + m12 * thdd[1] + hh * (2 * thd[0] * thd[1] + thd[1] ** 2),
                    m12 * thdd[0] + m22 * thdd[1] - hh * thd[0] ** 2])
    t1, t12 = th[0], th[0] + th[1]
    # Jacobians of the mass centres (and the tip) times the base acceleration
    j1 = np.array([[-l1 / 2 * np.sin(t1), 0], [l1 / 2 * np.cos(t1), 0]])
    j2 = np.array([[-l1 * np.sin(t1) - r2 * np.sin(t12), -r2 * np.sin(t12)],
                   [l1 * np.cos(t1) + r2 * np.cos(t12), r2 * np.cos(t12)]])
    jt = np.array([[-l1 * np.sin(t1) - l2 * np.sin(t12), -l2 * np.sin(t12)],
                   [l1 * np.cos(t1) + l2 * np.cos(t12), l2 * np.cos(t12)]])
    return tau + (m1 * j1.T + m2 * j2.T + payload * jt.T) @ base_acc


def test_rigid_limit_matches_closed_form_rigid_inverse_dynamics():
    """Stiffer links: torques converge to rigid-link inverse dynamics.

    On a rest-to-rest quintic motion the start excites ringing through the jerk only, so the
    flexible-minus-rigid torque falls like the vibration amplitude, ∝ 1/ω ∝ 1/√EI.
    """
    from dlcc.case import parse_case
    from dlcc.problem import build_problem

    data = case_dict("case1")
    data["path"]["duration_s"] = 1.0
    data["path"]["base"] = {"type": "segment", "start": [0.0, 0.0], "end": [0.3, 0.1],
                            "profile": {"type": "quintic"}}
    data["path"]["end_effector"] = {"type": "segment", "start": [1.5, 0.3], "end": [1.2, 1.0],
                                    "profile": {"type": "quintic"}}
    errors = []
    for stiffening in (10.0, 100.0):
        d = copy.deepcopy(data)
        for lk in d["links"]:
            lk["youngs_modulus_pa"] *= stiffening
        p = build_problem(parse_case(d))
        run = simulate(p, 0.5)
        rigid = np.array([_rigid_two_link_torque(0.96, 0.96, 1.2, 1.2, 0.5, r[0], r[1], r[2], b[4:6])
                          for r, b in zip(p.joint_ref, p.base_ref)])
        errors.append(np.abs(run.torque_nm - rigid).max() / np.abs(rigid).max())
    assert errors[1] < 0.02  # measured 0.0127
    assert errors[0] / errors[1] > 2.5  # √10 = 3.16 expected, measured 3.2


def test_divergence_is_reported_with_time_and_link_never_nan():
    p = reduced_problem("case1", duration_s=0.5, simulation={"divergence_deflection_fraction": 1e-5})
    run = simulate(p, 0.5)
    assert run.status == "diverged"
    assert "link" in run.message and "t = " in run.message and "exceeds" in run.message
    assert "([simulation] divergence_deflection_fraction = 1e-05 of its length)" in run.message  # the field to look at
    assert len(run.t_s) < len(p.t_s) and np.all(np.isfinite(run.torque_nm))


def test_mismatched_controller_equals_nominal_when_payloads_match():
    p = reduced_problem("case1", duration_s=0.3)
    a = simulate(p, 0.5)
    b = simulate(p, 0.5, controller_payload_kg=0.5)
    np.testing.assert_array_equal(a.torque_nm, b.torque_nm)
    c = simulate(p, 0.5, controller_payload_kg=0.45)  # controller underestimates the load: joints drift
    err = np.abs(c.q[:, p.arm.theta_index] - p.joint_ref[:, 0]).max()
    assert err > 1e-5 and c.completed


@pytest.mark.parametrize("name, elements, cutoff", [("case1", 1, None), ("case2", 8, 1000.0)])
def test_the_linearized_right_hand_side_is_the_forward_dynamics_under_its_torque(name, elements, cutoff):
    """The integrators' fast right-hand side (``linearized_rate``: eq. 9 by the Schur complement, calling nothing)
    against the generic path (the law told another payload that happens to be the plant's): its torque applied to
    the plant by forward dynamics (a Cholesky solve of the whole M) gives the same accelerations, and θ̈ = ν.
    Different algebra, so to rounding: 1e-9 relative."""
    from dlcc.control import linearized_rate, make_work
    from dlcc.problem import build_problem
    from dlcc.rate_kinds import RATE_LINEARIZED, RATE_SYSTEM, rate_kind

    problem = build_problem(reduced_problem(name, 0.3).case, n_elements=elements, component_cutoff_hz=cutoff)
    m = problem.case.dlcc.initial_payload_kg
    arm = problem.arm_with_payload(m)
    law = control_law(problem, arm, m)
    assert law.matched and rate_kind(0, law) == RATE_LINEARIZED
    assert rate_kind(0, law._replace(matched=False)) == RATE_SYSTEM
    n_u = arm.n_q - 2
    rng = np.random.default_rng(3)
    for row in problem.reference_rows(7)[1:]:
        y = 1e-3 * rng.normal(size=2 * n_u)
        work = make_work(arm.n_q)
        fast = np.empty(2 * n_u)
        linearized_rate(0, 0.1, row, y, law, arm.arrays, arm.arrays.payload, work, fast)
        tau_fast = work.tau[:arm.n_links].copy()
        same, tau_same = closed_loop_step(0.1, row, y, law, arm.arrays, arm.arrays.payload, make_work(arm.n_q))
        np.testing.assert_array_equal(same, fast)  # system_rate's path: the same arithmetic, bit for bit
        np.testing.assert_array_equal(tau_same, tau_fast)
        generic, tau = closed_loop_step(0.1, row, y, law._replace(matched=False), arm.arrays, arm.arrays.payload,
                                        make_work(arm.n_q))
        np.testing.assert_allclose(tau, tau_fast, rtol=1e-9, atol=1e-9 * np.abs(tau).max())
        np.testing.assert_allclose(generic, fast, rtol=1e-9, atol=1e-9 * np.abs(generic).max())
        th = arm.theta_index - 2  # the joints' places in the state
        th_d, thd_d, thdd_d = np.split(row[6:], 3)
        nu = thdd_d - law.kd * (y[n_u + th] - thd_d) - law.kp * (y[th] - th_d)  # eq. 10
        np.testing.assert_allclose(fast[n_u + th], nu, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("controller, told_kg", [("joint_pd", None), ("fe_feedforward_pd", None),
                                                ("feedback_linearization", 0.4)])
def test_the_direct_right_hand_side_of_a_law_on_the_measured_state_is_its_torque_on_the_plant(controller, told_kg):
    """The direct right-hand sides of the laws that act on the measured state: ``measured_rate`` (a servo law: its
    torque first, the rigid arm's inverse dynamics in the work arrays the plant fills after it) and
    the generic path of the paper's law told 0.4 kg on a 0.5 kg plant, through ``closed_loop_step``. The direct
    and generic paths agree bit for bit (they share the torque helpers, which the rigid inverse dynamics test
    checks against a closed form); what checks the physics here is independent: the accelerations are the
    plant's forward dynamics under that torque, solved with numpy on ``fem_model.dynamics.evaluate`` (1e-9
    relative: other algebra)."""
    from dlcc.case import with_controller
    from dlcc.control import control_torque, control_torques, make_work, measured_rate
    from dlcc.problem import build_problem
    from dlcc.rate_kinds import RATE_MEASURED, RATE_SYSTEM, rate_kind
    from fem_model.dynamics import evaluate

    base = reduced_problem("case1", 0.3)
    case, _ = with_controller(base.case, "", controller)
    problem = build_problem(case)
    m = case.dlcc.initial_payload_kg
    arm = problem.arm_with_payload(m)
    law = control_law(problem, arm, told_kg or m)
    assert rate_kind(0, law) == (RATE_SYSTEM if told_kg else RATE_MEASURED)
    n_u = arm.n_q - 2
    rng = np.random.default_rng(5)
    rows = problem.reference_rows()
    seen: list[tuple] = []
    for i in range(1, len(problem.t_s), 40):
        t, row = problem.t_s[i], rows[i]
        y = 1e-3 * rng.normal(size=2 * n_u)  # near the reference, off it
        y[arm.theta_index - 2] += row[6:6 + arm.n_links]
        dy, tau_direct = closed_loop_step(t, row, y, law, arm.arrays, arm.arrays.payload, make_work(arm.n_q))
        if not told_kg:  # the integrators' direct call: the same, bit for bit
            work = make_work(arm.n_q)
            direct = np.empty_like(dy)
            measured_rate(0, t, row, y, law, arm.arrays, arm.arrays.payload, work, direct)
            np.testing.assert_array_equal(direct, dy)
            np.testing.assert_array_equal(work.tau[:arm.n_links], tau_direct)
        q = np.concatenate([row[0:2], y[:n_u]])
        qd = np.concatenate([row[2:4], y[n_u:]])
        tau = control_torque(law, t, row, q, qd, arm.arrays)
        np.testing.assert_array_equal(tau_direct, tau)
        seen.append((t, row, q, qd, tau))
        mass, bias, _, _ = evaluate(arm, q, qd)
        force = -bias[2:] - mass[2:, :2] @ row[4:6]
        force[arm.theta_index - 2] += tau
        np.testing.assert_allclose(dy[n_u:], np.linalg.solve(mass[2:, 2:], force), rtol=1e-9,
                                   atol=1e-9 * np.abs(dy[n_u:]).max())
        np.testing.assert_array_equal(dy[:n_u], y[n_u:])
    # the batch form the MuJoCo rollouts use: the same torques, bit for bit
    t_s, refs, qs, qds, taus = (np.array(column) for column in zip(*seen, strict=True))
    batch = np.full_like(taus, np.nan)
    control_torques(law, t_s, refs, qs, qds, arm.arrays, batch)
    np.testing.assert_array_equal(batch, taus)


def test_the_rigid_open_loop_runs_on_the_measured_state_right_hand_side():
    """The rigid feed-forward (mode 1) is ``measured_rate`` under the zero-gain joint PD it runs with, which
    the integrators call directly: bit for bit ``system_rate``'s mode 1 (and its torque, the rigid inverse
    dynamics of the reference, whatever the state). A law with a gain is not that torque: it stays generic."""
    from dlcc.control import make_work, measured_rate, system_step
    from dlcc.rate_kinds import RATE_MEASURED, RATE_SYSTEM, rate_kind
    from dlcc.simulation import run_law

    problem = reduced_problem("case1", 0.3)
    plant = problem.arm_with_payload(0.5)
    law = run_law(problem, plant, 0.4, mode=1)  # the torque computed for 0.4 kg, the plant carrying 0.5 kg
    assert rate_kind(1, law) == RATE_MEASURED
    assert rate_kind(1, law._replace(kp=law.kp + 1.0)) == RATE_SYSTEM
    n_u = plant.n_q - 2
    rng = np.random.default_rng(11)
    taus = []
    for row in problem.reference_rows(9)[1:]:
        y = 1e-2 * rng.normal(size=2 * n_u)
        generic, tau = system_step(1, 0.1, row, y, law, plant.arrays, make_work(plant.n_q))
        work = make_work(plant.n_q)
        direct = np.empty_like(generic)
        measured_rate(1, 0.1, row, y, law, plant.arrays, plant.arrays.payload, work, direct)
        np.testing.assert_array_equal(direct, generic)
        np.testing.assert_array_equal(work.tau[:plant.n_links], tau)
        _, tau_other_state = system_step(1, 0.1, row, 2.0 * y, law, plant.arrays, make_work(plant.n_q))
        np.testing.assert_array_equal(tau_other_state, tau)  # open loop: the state does not enter the torque
        taus.append(tau)
    assert np.ptp(np.array(taus), axis=0).min() > 0.0  # the reference moves: the check is not of one constant


def test_the_base_mass_adds_its_mass_times_the_base_acceleration_to_the_base_force():
    """The base's own term of row 1 of eq. 1; the arm's is checked against Newton's law in
    tests/test_dynamics.py::test_base_force_is_the_rate_of_the_linear_momentum."""
    p = reduced_problem("case1", duration_s=0.3)
    heavy = dataclasses.replace(p, arm=dataclasses.replace(p.arm, base_mass_kg=10.0))
    a, b = simulate(p, 0.5), simulate(heavy, 0.5, arm=dataclasses.replace(p.arm_with_payload(0.5),
                                                                           base_mass_kg=10.0))
    np.testing.assert_allclose(b.base_force_n - a.base_force_n, 10.0 * p.base_ref[:, 4:6], atol=1e-9)


def test_rigid_feedforward_torque_is_rigid_inverse_dynamics():
    from dlcc.control import rigid_feedforward

    p = reduced_problem("case1", duration_s=0.3)
    plant = p.arm_with_payload(0.5)
    law = control_law(p, plant, 0.5)
    for i in range(0, len(p.t_s), 60):
        ref = p.reference_rows(i + 1)[i]
        tau = rigid_feedforward(ref, law, plant.arrays)
        r, b = p.joint_ref[i], p.base_ref[i]
        np.testing.assert_allclose(tau, _rigid_two_link_torque(0.96, 0.96, 1.2, 1.2, 0.5, r[0], r[1], r[2], b[4:6]),
                                   rtol=1e-10, atol=1e-9)


@pytest.mark.slow
def test_open_loop_torques_reproduce_the_desired_motion_on_a_rigid_arm():
    """Rigid-link feed-forward on stiffer and stiffer links: joint and tip errors fall like 1/EI."""
    from dlcc.case import parse_case
    from dlcc.problem import build_problem

    errors = []
    for stiffening in (1.0, 100.0):
        data = case_dict("case1")
        data["path"]["duration_s"] = 1.0
        for lk in data["links"]:
            lk["youngs_modulus_pa"] *= stiffening
        p = build_problem(parse_case(data))
        run = simulate(p, 0.5, control="rigid_feedforward")
        assert run.completed
        errors.append((run.peak_deviation_m, np.abs(run.q[:, p.arm.theta_index] - p.joint_ref[:, 0]).max()))
    assert errors[1][0] < 5e-6 and errors[1][1] < 1e-4  # measured 2.4e-6 m and 4.9e-5 rad at EI × 100
    assert errors[0][0] / errors[1][0] > 50 and errors[0][1] / errors[1][1] > 50  # ∝ 1/EI: 100 expected


def test_fe_feedforward_at_the_nominal_payload_is_the_closed_loop():
    """Computed-torque of the FE model replayed open loop on the same arm: identical motion;
    on a heavier arm the joints drift (no feedback). Under DOP853 for both (the method the open-loop sources run) the
    two integrations agree to 1e-9 in the states (measured 3.0e-10); under the default, the closed loop by exprb43
    at rtol 1e-5, to the two methods' errors."""
    p = reduced_problem("case1", duration_s=0.5, simulation={"method": "dop853"})
    closed = simulate(p, 0.5)
    replay = simulate(p, 0.5, control="fe_feedforward")
    np.testing.assert_allclose(replay.q, closed.q, atol=1e-9)
    # the torques agree to the two integrations' errors (each takes its own steps; max |Δτ| against a converged run
    # 9e-4 N·m at the default tolerances, docs/speed.md): measured 2.6e-5 N·m
    np.testing.assert_allclose(replay.torque_nm, closed.torque_nm, atol=1e-4)
    heavy = simulate(p, 0.8, controller_payload_kg=0.5, control="fe_feedforward")
    # the same torque history to integration accuracy (the nominal arm rides in another ODE with its
    # own steps; at the default tolerances torques carry errors up to about 1e-3 N·m, see
    # benchmarks/bench.py --convergence)
    np.testing.assert_allclose(heavy.torque_nm, closed.torque_nm, atol=2e-3)
    assert np.abs(heavy.q[:, p.arm.theta_index] - p.joint_ref[:, 0]).max() > 1e-3
    auto = reduced_problem("case1", duration_s=0.5)
    closed, replay = simulate(auto, 0.5), simulate(auto, 0.5, control="fe_feedforward")
    # exprb43 at rtol 1e-5 against DOP853 at 1e-6 on this one-element model: their max |Δτ| against a converged run
    # 1.6e-4 and 9.0e-4 N·m (benchmarks/bench.py --convergence), the states within about 4e-9: measured 2.9e-4 N·m
    # and 4.2e-9
    np.testing.assert_allclose(replay.q, closed.q, atol=1e-8)
    np.testing.assert_allclose(replay.torque_nm, closed.torque_nm, atol=1e-3)


def test_internal_dynamics_are_bounded_undamped_and_decay_with_damping():
    from dlcc.case import parse_case
    from dlcc.internal import internal_dynamics
    from dlcc.problem import build_problem
    from fem_model.modes import locked_joint_frequencies_hz

    p = reduced_problem("case1", duration_s=1.0)
    run = simulate(p, 0.5)
    free = internal_dynamics(p, run)
    # the fastest internal mode is the arm's fastest mode with its joints locked, at the same instants (the joints
    # follow θ_d): measured 489.949 Hz against 489.978 Hz, 6e-5 apart, the moving frame's weak coupling
    locked_hz = max(locked_joint_frequencies_hz(p.arm_with_payload(0.5), run.q[i]).max()
                    for i in np.linspace(0, len(run.t_s) - 1, 40).astype(int))
    assert free.max_frequency_hz == pytest.approx(locked_hz, rel=1e-3) and not free.growing
    data = case_dict("case1")
    data["path"]["duration_s"] = 1.0
    for lk in data["links"]:
        lk["damping_ratio"] = 0.05
    pd = build_problem(parse_case(data))
    damped = internal_dynamics(pd, simulate(pd, 0.5))
    # undamped: eigenvalues on the imaginary axis up to the weak non-conservative coupling of the moving
    # frame (measured 0.2 /s against ω ≈ 3000 /s); 5 % damping moves them all left (measured −0.42 /s)
    assert abs(free.max_real_eigenvalue_per_s) < 1e-3 * 2 * np.pi * free.max_frequency_hz
    assert damped.max_real_eigenvalue_per_s < -0.1
    assert damped.growth_ratio < free.growth_ratio


def test_the_internal_dynamics_check_is_the_papers_law_s_and_the_open_loops():
    """Under the joint PD the flexural block of the Jacobian is no dynamics of its own (dlcc.internal): a study
    under it has no internal-dynamics row (it flagged case 1 as growing, amplitude growth 1.01)."""
    import copy

    from dlcc.case import parse_case
    from dlcc.internal import applies_to
    from dlcc.problem import build_problem
    from dlcc.study import run_study

    data = copy.deepcopy(case_dict("case1"))
    data["path"]["duration_s"] = 0.3
    paper = build_problem(parse_case(data))
    data["control"] = {"type": "joint_pd"}
    pd = build_problem(parse_case(data))
    assert applies_to(paper, simulate(paper, 0.5)) and not applies_to(pd, simulate(pd, 0.5))
    assert applies_to(pd, simulate(pd, 0.5, control="rigid_feedforward"))
    assert run_study(pd, exact=False).internal is None and run_study(paper, exact=False).internal is not None


def test_a_batch_of_runs_is_the_runs_one_by_one_in_order():
    """Threads change nothing: the same results, bit for bit, in the payloads' order."""
    from dlcc.simulation import simulate_batch

    p = reduced_problem("case1", duration_s=0.1)
    payloads = [0.9, 0.0, 0.5]
    batch = simulate_batch(p, payloads, workers=2)
    for m, r in zip(payloads, batch, strict=True):
        one = simulate(p, m)
        assert r.payload_kg == m
        np.testing.assert_array_equal(r.q, one.q)
        np.testing.assert_array_equal(r.torque_nm, one.torque_nm)


def test_dop853_tableau_is_scipys():
    """The coefficients the compiled DOP853 uses are scipy's (Hairer's), to the last bit."""
    from scipy.integrate._ivp import dop853_coefficients as scipy_tableau

    from dlcc import dop853_tableau

    n = dop853_tableau.N_STAGES
    assert n == scipy_tableau.N_STAGES == 12
    np.testing.assert_array_equal(dop853_tableau.C, scipy_tableau.C[:n])
    np.testing.assert_array_equal(dop853_tableau.A, scipy_tableau.A[:n, :n])
    for name in ("B", "E3", "E5"):
        np.testing.assert_array_equal(getattr(dop853_tableau, name), getattr(scipy_tableau, name), err_msg=name)


def test_auto_method_is_the_controllers_choice():
    """``method = "auto"`` (the default) integrates the paper's law with exprb43 (accuracy-bound, its stiff linear
    part integrated exactly) and joint_pd with DOPRI5 (its stiff joint gain makes the step stability-bound, where
    DOPRI5 needs fewer evaluations), fe_feedforward_pd with exprb43 (since 2026-12-24, on every model), the
    open-loop sources with DOP853 whatever the controller, each at its own
    default tolerances unless the case sets them; the paper's law keeps its method when another controller
    integrates it (the finite-element feed-forward's table); a method the case names is kept; the run log records
    the setting, the closed loop's method and its tolerances."""
    from dlcc.app import log_settings
    from dlcc.case import load_case, with_controller
    from dlcc.controllers.law import FEEDBACK_LINEARIZATION
    from dlcc.problem import build_problem
    from dlcc.simulation import integration_method, integration_tolerances

    case, text = load_case("case1")
    assert case.simulation.method == "auto" and integration_method(case) == "exprb43"
    assert integration_tolerances(case, "exprb43") == (1e-5, 1e-7)
    assert integration_tolerances(case, "dop853") == integration_tolerances(case, "dopri5") == (1e-6, 1e-8)
    logged = log_settings(build_problem(case, text))
    assert (logged["closed_loop_method"], logged["rtol"], logged["atol"], logged["rtol_setting"]) == (
        "exprb43", 1e-5, 1e-7, "default")
    pd_case, pd_text = with_controller(case, text, "joint_pd")
    assert integration_method(pd_case) == "dopri5"
    logged = log_settings(build_problem(pd_case, pd_text))
    assert (logged["method"], logged["closed_loop_method"]) == ("auto", "dopri5") and "5(4)" in logged["integrator"]
    assert integration_method(pd_case, "rigid_feedforward") == "dop853"  # an open loop: no stiff gain
    assert integration_method(pd_case, "fe_feedforward") == integration_method(case, "fe_feedforward") == "dop853"
    assert integration_method(pd_case, law_kind=FEEDBACK_LINEARIZATION) == "exprb43"
    ff_case, _ = with_controller(case, text, "fe_feedforward_pd")
    assert integration_method(ff_case) == "exprb43"
    named = pd_case.model_copy(update={"simulation": pd_case.simulation.model_copy(
        update={"method": "dop853", "rtol": 1e-7})})
    assert integration_method(named) == "dop853"
    assert integration_tolerances(named, "dop853") == pytest.approx((1e-7, 1e-9), rel=1e-12)  # atol follows rtol
    both = named.model_copy(update={"simulation": named.simulation.model_copy(update={"atol": 3e-8})})
    assert integration_tolerances(both, "exprb43") == (1e-7, 3e-8)


def test_auto_runs_a_soft_model_with_dop853():
    """Under "auto" the paper's law runs exprb43 on a model whose fastest clamped–free link mode is at least 200 Hz
    and DOP853 below, where the explicit pair's long steps cost less than the exponential method's 20 ms refreshes
    (case 1 with I = 5.5e-9 m⁴: 143 Hz, 21.4 ms against 32.7 ms; docs/speed.md). The fastest mode is the finite-element
    (or reduced) model's: on case 1 the one-element beam's second mode, 451 Hz (√10 lower at I / 10), and a
    2-element mesh's fourth, 2,827 Hz. The run and its log say DOP853."""
    from dlcc.app import log_settings
    from dlcc.simulation import EXPONENTIAL_FROM_HZ, fastest_link_mode_hz, integration_method

    data = case_dict("case1")
    data["path"]["duration_s"] = 0.3
    stiff = build_problem(parse_case(data))
    for lk in data["links"]:
        lk["area_moment_m4"] = 5.5e-9
    soft = build_problem(parse_case(data))
    assert fastest_link_mode_hz(stiff.arm) == pytest.approx(451.1, abs=0.5)
    assert fastest_link_mode_hz(soft.arm) == pytest.approx(451.1 / 10 ** 0.5, abs=0.5)
    assert fastest_link_mode_hz(soft.arm) < EXPONENTIAL_FROM_HZ
    assert fastest_link_mode_hz(build_problem(parse_case(data), n_elements=2).arm) > EXPONENTIAL_FROM_HZ
    assert integration_method(stiff.case, arm=stiff.arm) == "exprb43"
    assert integration_method(soft.case, arm=soft.arm) == "dop853" == log_settings(soft)["closed_loop_method"]
    data["simulation"] = {"method": "dop853"}
    named = build_problem(parse_case(data))
    run, dop = simulate(soft, 0.5), simulate(named, 0.5)
    assert run.n_rhs == dop.n_rhs
    np.testing.assert_array_equal(run.q, dop.q)


@pytest.mark.parametrize(("controller", "coarse_method", "fine_method"),
                         [("joint_pd", "dopri5", "exprb43"), ("fe_feedforward_pd", "exprb43", "exprb43")])
def test_auto_runs_each_pd_controller_with_its_method_by_mesh(controller, coarse_method, fine_method):
    """Under "auto" the joint PD runs DOPRI5 on the case files' one element per link and on links softer than its
    ``EXPONENTIAL_FROM_HZ`` (1000 Hz), and the exponential method on a reduced mesh (its constraint modes near 3 kHz);
    the finite-element feed-forward runs the exponential method on both (judged on its plant; docs/speed.md, "The PD
    controllers on fine meshes" and "The finite-element feed-forward on the exponential method"). The log records
    the method; the run on the reduced mesh is the one a case naming the exponential method gets, to the bit (for the
    feed-forward its table too, the paper's law on its one-element model, which "auto" runs with exprb43)."""
    from dlcc.app import log_settings
    from dlcc.case import with_controller
    from dlcc.simulation import integration_method

    data = case_dict("case1")
    data["path"]["duration_s"] = 0.3
    case, text = with_controller(parse_case(data), "", controller)
    runs = {}
    for method in ("auto", fine_method):
        named = case.model_copy(update={"simulation": case.simulation.model_copy(update={"method": method})})
        coarse = build_problem(named, text)
        fine = build_problem(named, text, n_elements=4, component_cutoff_hz=1000.0)
        assert integration_method(named, arm=coarse.arm) == (coarse_method if method == "auto" else method)
        assert integration_method(named, arm=fine.arm) == fine_method
        assert log_settings(fine, 4, 1000.0)["closed_loop_method"] == fine_method
        own = coarse if controller == "fe_feedforward_pd" else fine  # the feed-forward on a plant finer than its model
        runs[method] = simulate(own, 0.5, arm=fine.arm_with_payload(0.5))
    assert runs["auto"].completed
    assert runs["auto"].n_rhs == runs[fine_method].n_rhs
    np.testing.assert_array_equal(runs["auto"].q, runs[fine_method].q)


# DOP853, DOPRI5, and exprb43 on the linearized and on the measured-state right-hand side
@pytest.mark.parametrize(("controller", "method"), [("feedback_linearization", "dop853"), ("joint_pd", "dopri5"),
                                                     ("feedback_linearization", "auto"), ("joint_pd", "auto")])
def test_a_run_judged_as_it_goes_is_the_full_run_up_to_the_end_of_its_first_violation(controller, method,
                                                                                       monkeypatch):
    """``stop_at_violation`` pauses the integrator every few samples to judge the run (here every 7, hundreds of
    pauses) and resumes it where it stopped: a feasible run is the full run to the bit, with the same
    evaluations; an infeasible one is the full run's prefix up to the last sample of its first violation, and
    stops there, its margin that violation's depth."""
    import dlcc.simulation as simulation
    from dlcc.capacity import verify
    from dlcc.simulation import RunStatus, violated_samples

    monkeypatch.setattr(simulation, "JUDGEMENTS_PER_RUN", 10_000)
    monkeypatch.setattr(simulation, "JUDGE_MIN_SAMPLES", 7)
    data = copy.deepcopy(case_dict("case1"))
    data["path"]["duration_s"] = 0.3
    data["control"] = {"type": controller} if controller == "joint_pd" else data["control"]
    data["simulation"] = {**data.get("simulation", {}), "method": method}
    p = build_problem(parse_case(data))
    feasible = simulate(p, 0.2)
    assert feasible.completed and verify(feasible, p.case.dlcc.accuracy_bound_m).margin > 0.0
    judged = simulate(p, 0.2, stop_at_violation=True)
    assert judged.status == RunStatus.COMPLETED and judged.n_rhs == feasible.n_rhs
    heavy = 2.0
    full = simulate(p, heavy)
    data["dlcc"]["accuracy_bound_m"] = 0.5 * full.peak_deviation_m  # judges only: the same motion
    p = build_problem(parse_case(data))
    bad = violated_samples(p, full.tip_m, full.desired_tip_m, full.torque_nm, full.qd[:, p.arm.theta_index])
    first = int(np.flatnonzero(bad)[0])
    end = first + int(np.flatnonzero(~bad[first:])[0])  # the first sample that meets both bounds again
    assert full.completed and 7 < first < end < len(full.t_s) - 20  # a violation within the path, not at a pause
    stopped = simulate(p, heavy, stop_at_violation=True)
    assert stopped.status == RunStatus.STOPPED_INFEASIBLE and len(stopped.t_s) == end
    assert f"t = {full.t_s[end - 1]:.4g} s" in stopped.message and stopped.n_rhs < full.n_rhs
    for run, whole in ((judged, feasible), (stopped, full)):
        for name in simulation.SAMPLED_FIELDS:
            np.testing.assert_array_equal(getattr(run, name), getattr(whole, name)[:len(run.t_s)], err_msg=name)
    v, whole = verify(stopped, p.case.dlcc.accuracy_bound_m), verify(full, p.case.dlcc.accuracy_bound_m)
    assert not v.feasible and whole.margin <= v.margin < 0.0
    depth = min(1.0 - full.deviation_norm_m[:end].max() / p.case.dlcc.accuracy_bound_m,
                1.0 - full.torque_usage[:end].max())  # the whole run's margin over its first violation
    assert v.margin == pytest.approx(depth, rel=1e-12)
