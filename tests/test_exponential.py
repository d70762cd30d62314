"""The exponential Rosenbrock integrator (``[simulation] method = "exprb43"``, :mod:`dlcc.exponential`)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm

from dlcc.case import parse_case
from dlcc.errors import IntegrationError
from dlcc.exponential import half_basis, phi_rows, phi_values, quadrature_output
from dlcc.lapack import real_eigenvectors
from dlcc.problem import build_problem
from dlcc.simulation import integration_method, simulate
from tests.cases import case_dict, reduced_problem


@pytest.mark.parametrize("z", [0.0, 1e-8, 0.3 - 0.2j, 0.49j, 0.51, -0.6 + 0.1j, 3.0 + 40.0j, -30.0 + 200.0j, -2e4,
                               1.5e3j])
def test_phi_values_are_the_phi_functions(z):
    """φ_k(z) is the top-right entry of exp of the (k+1)×(k+1) matrix [[z, 1, 0, …], [0, 0, 1, …], …] (Al-Mohy &
    Higham 2011, Thm 2.1): both branches (Taylor below |z| = 0.5, the recurrence from e^z above), stiff and
    oscillatory arguments, to 1e-12 relative (the recurrence loses about 150 ulps near |z| = 0.5)."""
    out = np.empty(4, complex)
    phi_values(complex(z), out)
    for k in range(1, 5):
        a = np.zeros((k + 1, k + 1), complex)
        a[0, 0] = z
        for i in range(k):
            a[i, i + 1] = 1.0
        expected = expm(a)[0, k] if abs(z) < 1e3 else _phi_closed_form(k, complex(z))
        assert out[k - 1] == pytest.approx(expected, rel=1e-12, abs=1e-300), k


def _phi_closed_form(k: int, z: complex) -> complex:
    """φ_k(z) = (e^z − Σ_{j<k} z^j / j!) / z^k, accurate where |z| is large (no cancellation)."""
    return (np.exp(z) - sum(z ** j / math.factorial(j) for j in range(k))) / z ** k


@pytest.mark.parametrize("theta", [0.3, 1.0])
def test_the_step_and_its_outputs_are_the_variation_of_constants_integral(theta):
    """:func:`quadrature_output` (the step's result at θ = 1, an output time inside it below) against the integral
    it stands for, y + ∫₀^{θh} e^{(θh−σ)L} [f + σ w + a (σ/h)² + b (σ/h)³] dσ by adaptive quadrature, on an
    underdamped oscillator (hω = 1.5, so the φ-functions of both branches enter) with a remainder of both
    powers: to 1e-12 relative. Catches a wrong power of θ or a dropped term, which on a whole run hide below the
    integrator's own error."""
    omega, zeta, h = 150.0, 0.05, 0.01
    lin = np.array([[0.0, 1.0], [-omega ** 2, -2 * zeta * omega]])
    y, f, w = np.array([0.3, -2.0]), np.array([-2.0, 40.0]), np.array([5.0, -300.0])
    a, b = np.array([1e-3, 0.2]), np.array([-2e-3, 0.5])
    lam, vec = np.linalg.eig(lin)
    vinv = np.linalg.inv(vec)
    out = np.empty(2)
    phis = np.empty((2, 4), complex)
    phi_rows(theta * h, lam.astype(complex), phis)
    quadrature_output(theta, h, phis, vinv @ f, vinv @ w, vinv @ (2 * h * a), vinv @ (6 * h * b), vec, y,
                      np.empty(2, complex), out)
    tau = theta * h
    integral, _ = quad_vec(lambda s: expm((tau - s) * lin) @ (f + s * w + a * (s / h) ** 2 + b * (s / h) ** 3),
                           0.0, tau, epsabs=1e-15, epsrel=1e-13)
    np.testing.assert_allclose(out, y + integral, rtol=1e-12, atol=1e-14)


def _arm_like_matrix(rng, pairs_omega_zeta, reals):
    """A real L = S D S⁻¹ with D block-diagonal: one 2×2 block [[0, ω], [−ω, −2ζω]] per (ω, ζ) and the ``reals`` on
    the diagonal, in a random, well-conditioned basis S."""
    n = 2 * len(pairs_omega_zeta) + len(reals)
    d = np.zeros((n, n))
    for k, (w, z) in enumerate(pairs_omega_zeta):
        d[2 * k:2 * k + 2, 2 * k:2 * k + 2] = [[0.0, w], [-w, -2 * z * w]]
    for k, r in enumerate(reals):
        d[2 * len(pairs_omega_zeta) + k, 2 * len(pairs_omega_zeta) + k] = r
    s = rng.standard_normal((n, n)) + 4 * np.eye(n)
    return s @ d @ np.linalg.inv(s)


def _full_basis_condition(wi, basis):
    """‖V‖∞ ‖V⁻¹‖∞ of LAPACK's eigenvectors as a full complex basis: a + ib, a − ib for each pair."""
    full = basis.astype(complex)
    for j in np.nonzero(wi > 0)[0]:
        full[:, j], full[:, j + 1] = basis[:, j] + 1j * basis[:, j + 1], basis[:, j] - 1j * basis[:, j + 1]
    return np.abs(full).sum(axis=1).max() * np.abs(np.linalg.inv(full)).sum(axis=1).max()


def test_real_eigenvectors_is_lapacks_real_decomposition():
    """:func:`real_eigenvectors` (``dgeev`` called from compiled code): L a = α a − β b and L b = β a + α b for each
    pair α ± iβ with columns a, b, L v = λ v for each real one, to 1e-12 of ‖L‖ (backward-stable QR: a few ulps of
    ‖L‖ times n); the eigenvalues numpy's; pairs consecutive with the positive imaginary part first; unit-norm
    eigenvectors; the input untouched; a non-finite or non-square matrix a LinAlgError, as numpy's; an empty one
    empty arrays. (Distinct real eigenvalues:
    a repeated one may come out as a pair ± a tiny imaginary part, the next tests' subject.)"""
    lin = _arm_like_matrix(np.random.default_rng(5), ((150.0, 0.0), (900.0, 0.02), (3e3, 0.3)), (-1.0, -2.0, -7.0))
    copy = lin.copy()
    wr, wi, basis = real_eigenvectors(lin)
    np.testing.assert_array_equal(lin, copy)
    np.testing.assert_allclose(np.sort_complex(wr + 1j * wi), np.sort_complex(np.linalg.eigvals(lin)),
                               rtol=1e-10)
    scale = np.abs(lin).max()
    j, pairs = 0, 0
    while j < lin.shape[0]:
        if wi[j] != 0.0:
            assert wi[j] > 0.0 and wi[j + 1] == -wi[j] and wr[j + 1] == wr[j]
            a, b = basis[:, j], basis[:, j + 1]
            np.testing.assert_allclose(lin @ a, wr[j] * a - wi[j] * b, rtol=0, atol=1e-12 * scale)
            np.testing.assert_allclose(lin @ b, wi[j] * a + wr[j] * b, rtol=0, atol=1e-12 * scale)
            assert math.hypot(np.linalg.norm(a), np.linalg.norm(b)) == pytest.approx(1.0, rel=1e-12)
            j, pairs = j + 2, pairs + 1
        else:
            v = basis[:, j]
            np.testing.assert_allclose(lin @ v, wr[j] * v, rtol=0, atol=1e-12 * scale)
            assert np.linalg.norm(v) == pytest.approx(1.0, rel=1e-12)
            j += 1
    assert pairs == 3
    bad = lin.copy()
    bad[2, 3] = np.nan
    with pytest.raises(np.linalg.LinAlgError, match="infs or NaNs"):
        real_eigenvectors(bad)
    with pytest.raises(np.linalg.LinAlgError, match="square"):  # LAPACK would read past a non-square array
        real_eigenvectors(np.ones((4, 3)))
    assert [x.shape for x in real_eigenvectors(np.empty((0, 0)))] == [(0,), (0,), (0, 0)]


def test_the_half_basis_gives_the_full_bases_step():
    """:func:`half_basis` keeps one eigenvalue of each conjugate pair of a real L and every real one: on a real 9×9
    L with three undamped-to-damped pairs and three real eigenvalues (a repeated one among them, as the paper's
    gains give on two joints), 6 of 9 kept (5 if the repeated one splits), and the step's quadrature
    (:func:`quadrature_output`) in it equals the full complex basis's (numpy's ``eig``) to 1e-12 relative, at θ = 1
    and inside the step: a wrong sign of the imaginary part or a wrong factor of a pair's row would be O(1) off. Its
    condition number is ‖V‖∞ ‖V⁻¹‖∞ of the same eigenvectors as a full complex basis to 1e-10 (not numpy's basis: a
    repeated eigenvalue's eigenvectors are any basis of its eigenspace)."""
    rng = np.random.default_rng(3)
    lin = _arm_like_matrix(rng, ((150.0, 0.0), (900.0, 0.02), (3e3, 0.3)), (-1.0, -1.0, -7.0))
    wr, wi, basis = real_eigenvectors(lin)
    lam_h, vec_h, vinv_h, cond = half_basis(wr, wi, basis, np.linalg.inv(basis))
    m = lam_h.shape[0]  # 6, or 5 where LAPACK returns the repeated −1 as a split "pair"
    assert m == 9 - np.count_nonzero(wi > 0) and m in (5, 6) and vec_h.shape == (9, m) and vinv_h.shape == (m, 9)
    assert cond == pytest.approx(_full_basis_condition(wi, basis), rel=1e-10)
    lam, vec = np.linalg.eig(lin.astype(complex))
    vinv = np.linalg.inv(vec)
    y, f, w, a3, a4 = (rng.standard_normal(9) for _ in range(5))
    h = 2e-3
    for theta in (0.37, 1.0):
        outs = []
        for lm, v, vi in ((lam, vec, vinv), (lam_h, vec_h, vinv_h)):
            phis = np.empty((lm.shape[0], 4), complex)
            phi_rows(theta * h, lm, phis)
            out = np.empty(9)
            quadrature_output(theta, h, phis, vi @ f, vi @ w, vi @ a3, vi @ a4, v, y, np.empty(lm.shape[0], complex),
                              out)
            outs.append(out)
        np.testing.assert_allclose(outs[1], outs[0], rtol=1e-12, atol=1e-12 * np.abs(outs[0]).max())


@pytest.mark.parametrize(("seed", "scale"), [(0, 1.0), (3, 1e4), (3, 1e5), (2, 1e5)])
def test_the_half_basis_of_a_near_defective_linear_part_gives_the_exact_step(seed, scale):
    """A double real eigenvalue with one eigenvector (−20, a Jordan block: what the critically damped gains λ1² =
    4 λ2 give) beside an undamped pair, in a badly scaled basis. LAPACK splits the double eigenvalue into two real
    ones or into −20 ± a tiny imaginary part (into a pair on all four below, on this build); either way the step
    y + h φ₁(hL) f in :func:`half_basis` is the exact one (by ``expm`` of the augmented matrix) to 1e-10 relative,
    since a split pair's halves are exactly conjugate in the real decomposition (measured: at most 2e-13; numpy's
    full complex basis is only good to 5e-10 on these). Its condition number is the full basis's. (Halving such a
    split taken from the complex decomposition, whose halves are conjugate only to rounding, was 7e-2, 6.0 and 0.11
    off on the last three; it broke the matched-model mismatch runs, ``tests/test_reproduce.py``.)"""
    rng = np.random.default_rng(seed)
    d = np.zeros((6, 6))
    d[0:2, 0:2] = [[0.0, 300.0], [-300.0, 0.0]]
    d[2:4, 2:4] = [[-20.0, 1.0], [0.0, -20.0]]
    d[4, 4], d[5, 5] = -3.0, -7.0
    s = rng.standard_normal((6, 6)) + 3 * np.eye(6)
    s[:, :3] *= scale
    lin = s @ d @ np.linalg.inv(s)
    wr, wi, basis = real_eigenvectors(lin)
    lam_h, vec_h, vinv_h, cond = half_basis(wr, wi, basis, np.linalg.inv(basis))
    # here a pair's row of V⁻¹ is the largest (1e6–1e8 times a real one's), so this catches a lost ½ in it; to 1e-6,
    # since either inverse of a basis of condition 1e9 is good to about cond × ε = 2e-7
    assert cond == pytest.approx(_full_basis_condition(wi, basis), rel=1e-6)
    y, f, h = rng.standard_normal(6), rng.standard_normal(6), 5e-3
    phis = np.empty((lam_h.shape[0], 4), complex)
    phi_rows(h, lam_h, phis)
    zero = np.zeros(lam_h.shape[0], complex)
    out = np.empty(6)
    quadrature_output(1.0, h, phis, vinv_h @ f, zero, zero, zero, vec_h, y, np.empty(lam_h.shape[0], complex), out)
    augmented = np.zeros((7, 7))
    augmented[:6, :6], augmented[:6, 6] = h * lin, h * f
    exact = y + expm(augmented)[:6, 6]
    np.testing.assert_allclose(out, exact, rtol=0, atol=1e-10 * np.abs(exact).max())


def test_an_unusable_jacobian_is_an_integration_error_not_a_diverged_arm(monkeypatch):
    """The exponential method's eigenbasis too ill-conditioned (its status) or not computable (LAPACK's error on a
    defective or non-finite Jacobian) is the method's failure, not the arm's: :class:`IntegrationError`, naming the
    method and the time, never a diverged run that a capacity search would score infeasible. The kernel's own
    paths to it need a case no shipped one is near (cond 5e3–3e5 against 1e10), so the kernel is replaced."""
    import dlcc.simulation as simulation
    from dlcc.integrator import STATUS_ILL_CONDITIONED

    p = reduced_problem("case1", 0.1, simulation={"method": "exprb43"})

    def ill_conditioned(mode, y0, segment, t_end, t_out, options, law, arm, y_out, carry):
        return STATUS_ILL_CONDITIONED, 0, segment.t_start_s + 0.01, y0, 1

    def defective(*args):
        raise np.linalg.LinAlgError("Matrix is singular to machine precision.")

    for kernel, words in ((ill_conditioned, "ill-conditioned"), (defective, "singular")):
        monkeypatch.setitem(simulation.INTEGRATORS, "exprb43", kernel)
        with pytest.raises(IntegrationError, match=f"'exprb43'.*t = 0.*{words}.*dop853"):
            simulate(p, 0.5)


def test_under_auto_an_unusable_jacobian_falls_back_to_dop853(monkeypatch):
    """The default ("auto", exprb43 for the paper's law) must not fail where DOP853 would not: the run is made again
    with DOP853 at DOP853's default tolerances (the case sets none), the same run as a case naming DOP853 gets, and
    says why. A stopped search run falls back too (the capacity search sees the same run either way)."""
    import dlcc.simulation as simulation
    from dlcc.integrator import STATUS_ILL_CONDITIONED

    auto = reduced_problem("case1", 0.1)
    named = reduced_problem("case1", 0.1, simulation={"method": "dop853"})

    def ill_conditioned(mode, y0, segment, t_end, t_out, options, law, arm, y_out, carry):
        return STATUS_ILL_CONDITIONED, 0, segment.t_start_s + 0.01, y0, 1

    monkeypatch.setitem(simulation.INTEGRATORS, "exprb43", ill_conditioned)
    for stop in (False, True):
        run, dop = simulate(auto, 0.5, stop_at_violation=stop), simulate(named, 0.5, stop_at_violation=stop)
        assert run.completed and run.n_rhs == dop.n_rhs
        np.testing.assert_array_equal(run.q, dop.q)
        assert "ill-conditioned" in run.extras["integration_fallback"]
        assert "DOP853 instead, at rtol 1e-06, atol 1e-08" in run.extras["integration_fallback"]
        assert "integration_fallback" not in dop.extras


def test_exprb43_agrees_with_dop853_at_tight_tolerances():
    """The same closed loop (case 1, reduced 4-element model, 0.3 s) by both methods at tight tolerances: the states
    on the output grid agree to 1e-10 (q in rad and m; exprb43 at rtol 1e-9, DOP853 at 1e-10; measured 1.1e-11, and
    7.9e-9 in q̇). Its evaluations are pinned within 15 % of the 66,965 measured: the method's order shows in them
    (a wrong stage coefficient took 95,209, w without ∂f/∂t 756,291)."""
    runs = {}
    for method, rtol in (("exprb43", 1e-9), ("dop853", 1e-10)):
        data = case_dict("case1")
        data["path"]["duration_s"] = 0.3
        data["simulation"] = {**data.get("simulation", {}), "method": method, "rtol": rtol, "atol": rtol / 100}
        runs[method] = simulate(build_problem(parse_case(data), n_elements=4, component_cutoff_hz=1000.0), 0.5)
    a, b = runs["exprb43"], runs["dop853"]
    assert a.completed and b.completed
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.qd, b.qd, rtol=0, atol=1e-6)  # rates up to ~1e3 times the coordinates (kHz modes)
    assert 0.85 * 66_965 < a.n_rhs < 1.15 * 66_965


def test_exprb43_needs_a_fraction_of_dop853s_evaluations_at_the_same_accuracy():
    """What the method is for (docs/speed.md): on case 2's reduced 4-element model, exprb43 at rtol 1e-5 against
    DOP853 at its default 1e-6, both against DOP853 at rtol 1e-10. Over the first 0.8 s it takes under a quarter of
    the evaluations (measured: 17,801 against 93,567), and its peak deviation and peak torques are as close to the
    converged run's: within 3e-5 relative (measured 6.6e-7 and 1.8e-6; DOP853's 4.9e-8 and 1.7e-5). Its states on
    the output grid are within 1e-8 of the converged run's (measured 3.6e-9; a wrong stage coefficient 3.1e-8)."""
    def run(method, rtol):
        data = case_dict("case2")
        data["path"]["duration_s"] = 0.8
        data["simulation"] = {**data.get("simulation", {}), "method": method, "rtol": rtol, "atol": rtol / 100}
        return simulate(build_problem(parse_case(data), n_elements=4, component_cutoff_hz=1000.0), 0.5)

    exp, rk, ref = run("exprb43", 1e-5), run("dop853", 1e-6), run("dop853", 1e-10)
    assert exp.completed and exp.n_rhs < 0.25 * rk.n_rhs
    assert np.abs(exp.q - ref.q).max() < 1e-8
    for r in (exp, rk):
        assert r.peak_deviation_m == pytest.approx(ref.peak_deviation_m, rel=3e-5)
        np.testing.assert_allclose(np.abs(r.torque_nm).max(axis=0), np.abs(ref.torque_nm).max(axis=0), rtol=3e-5)


@pytest.mark.slow  # 5.5 s: the quick suite's dearest test
def test_under_the_joint_pd_near_the_capacity_exprb43_is_as_accurate_as_dopri5_in_a_fraction_of_its_evaluations():
    """The joint PD's stiff joint gain (real eigenvalues near −2e5 s⁻¹) bounds DOPRI5's step by stability; exprb43,
    its method under "auto" on reduced meshes, integrates it exactly. Case 2 at one element per link (named, for a
    short test; "auto" keeps DOPRI5 there, and the reduced models gain more) and 16 kg, near its capacity
    (docs/speed.md, "The PD controllers on fine meshes"), against DOPRI5 at rtol 1e-9: both at their defaults are
    within 2e-5 of its peak deviation and peak torques (measured 5.4e-7 and 1.3e-7), and exprb43 takes under a
    quarter of DOPRI5's evaluations (measured 17,091 against 160,389). With the directional difference's increment
    at 1e-7 s, as until 2026-12-24, rounding bound its steps: 671,149 evaluations."""
    from dlcc.case import load_case, with_controller

    case, text = with_controller(*load_case("case2"), "joint_pd")

    def run(method, rtol=None):
        update = {"method": method} if rtol is None else {"method": method, "rtol": rtol, "atol": rtol / 100}
        named = case.model_copy(update={"simulation": case.simulation.model_copy(update=update)})
        return simulate(build_problem(named, text), 16.0)

    exp, rk, ref = run("exprb43"), run("dopri5"), run("dopri5", 1e-9)
    assert integration_method(case, arm=build_problem(case, text, n_elements=4, component_cutoff_hz=1000.0).arm) == (
        "exprb43")
    assert exp.completed and exp.n_rhs < 0.25 * rk.n_rhs
    for r in (exp, rk):
        assert r.peak_deviation_m == pytest.approx(ref.peak_deviation_m, rel=2e-5)
        np.testing.assert_allclose(np.abs(r.torque_nm).max(axis=0), np.abs(ref.torque_nm).max(axis=0), rtol=2e-5)


def test_under_the_fe_feedforward_pd_on_a_finer_plant_exprb43_is_as_accurate_as_dop853_in_a_fraction_of_its_work():
    """The finite-element feed-forward's loop (its controller's model the case's one element per link) on case 2's
    reduced 8-element plant, its method under "auto" since 2026-12-24, at 16 kg: exprb43 and DOP853 at their
    defaults against DOP853 at rtol 1e-10 over the first 0.6 s. Both are within 5e-5 of its peak deviation and within
    1e-5 of its peak torques (measured 2.5e-5 and 1.1e-6 for exprb43, at its rtol 1e-5; DOP853's 1.2e-8 and 1.6e-7),
    and exprb43 takes under a quarter of DOP853's evaluations (measured 59,061 against 375,687; docs/speed.md, "The
    finite-element feed-forward on the exponential method")."""
    from dlcc.case import with_controller

    data = case_dict("case2")
    data["path"]["duration_s"] = 0.6
    case, text = with_controller(parse_case(data), "", "fe_feedforward_pd")

    def run(method, rtol=None):
        update = {"method": method} if rtol is None else {"method": method, "rtol": rtol, "atol": rtol / 100}
        named = case.model_copy(update={"simulation": case.simulation.model_copy(update=update)})
        plant = build_problem(named, text, n_elements=8, component_cutoff_hz=1000.0)
        return simulate(build_problem(named, text), 16.0, arm=plant.arm_with_payload(16.0))

    plant = build_problem(case, text, n_elements=8, component_cutoff_hz=1000.0)
    assert integration_method(case, arm=plant.arm) == integration_method(case, arm=build_problem(case, text).arm) == (
        "exprb43")
    exp, rk, ref = run("auto"), run("dop853"), run("dop853", 1e-10)
    assert exp.completed and exp.n_rhs < 0.25 * rk.n_rhs
    for r in (exp, rk):
        assert r.peak_deviation_m == pytest.approx(ref.peak_deviation_m, rel=5e-5)
        np.testing.assert_allclose(np.abs(r.torque_nm).max(axis=0), np.abs(ref.torque_nm).max(axis=0), rtol=1e-5)


def test_the_method_is_a_case_setting_and_is_logged():
    from dlcc.app import log_settings

    p = reduced_problem("case1", 0.2, simulation={"method": "exprb43", "rtol": 1e-5, "atol": 1e-7})
    assert integration_method(p.case) == "exprb43" == integration_method(p.case, "fe_feedforward")
    assert integration_method(p.case, "rigid_feedforward") == "dop853"  # where exprb43 is worse (docs/speed.md)
    assert "exprb43" in log_settings(p)["integrator"]
    run = simulate(p, 0.5)
    assert run.completed and run.peak_deviation_m > 0.0
