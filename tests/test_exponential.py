"""The exponential Rosenbrock integrator (``[simulation] method = "exprb43"``, :mod:`dlcc.exponential`)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from dlcc.case import parse_case
from dlcc.exponential import phi_values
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


def test_exprb43_agrees_with_dop853_at_tight_tolerances():
    """The same closed loop (case 1, reduced 4-element model, 0.3 s) by both methods at tight tolerances: the states
    on the output grid agree to 1e-9 (q in rad and m; exprb43 at rtol 1e-9, DOP853 at 1e-10; measured 1.1e-11, and
    7.9e-9 in q̇), which checks the stages, the φ products and the output quadrature."""
    runs = {}
    for method, rtol in (("exprb43", 1e-9), ("dop853", 1e-10)):
        data = case_dict("case1")
        data["path"]["duration_s"] = 0.3
        data["simulation"] = {**data.get("simulation", {}), "method": method, "rtol": rtol, "atol": rtol / 100}
        runs[method] = simulate(build_problem(parse_case(data), n_elements=4, component_cutoff_hz=1000.0), 0.5)
    a, b = runs["exprb43"], runs["dop853"]
    assert a.completed and b.completed
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.qd, b.qd, rtol=0, atol=1e-6)  # rates up to ~1e3 times the coordinates (kHz modes)


def test_exprb43_needs_a_fraction_of_dop853s_evaluations_at_the_same_accuracy():
    """What the method is for (docs/speed.md): on case 2's reduced 4-element model, exprb43 at rtol 1e-5 against
    DOP853 at its default 1e-6, both against DOP853 at rtol 1e-10. Over the first 0.8 s it takes under a quarter of
    the evaluations (measured: 17,801 against 93,567), and its peak deviation and peak torques are as close to the
    converged run's: within 3e-5 relative (measured 6.6e-7 and 1.8e-6; DOP853's 4.9e-8 and 1.7e-5)."""
    def run(method, rtol):
        data = case_dict("case2")
        data["path"]["duration_s"] = 0.8
        data["simulation"] = {**data.get("simulation", {}), "method": method, "rtol": rtol, "atol": rtol / 100}
        return simulate(build_problem(parse_case(data), n_elements=4, component_cutoff_hz=1000.0), 0.5)

    exp, rk, ref = run("exprb43", 1e-5), run("dop853", 1e-6), run("dop853", 1e-10)
    assert exp.completed and exp.n_rhs < 0.25 * rk.n_rhs
    for r in (exp, rk):
        assert r.peak_deviation_m == pytest.approx(ref.peak_deviation_m, rel=3e-5)
        np.testing.assert_allclose(np.abs(r.torque_nm).max(axis=0), np.abs(ref.torque_nm).max(axis=0), rtol=3e-5)


def test_the_method_is_a_case_setting_and_is_logged():
    from dlcc.app import log_settings

    p = reduced_problem("case1", 0.2, simulation={"method": "exprb43", "rtol": 1e-5, "atol": 1e-7})
    assert integration_method(p.case) == "exprb43" == integration_method(p.case, "fe_feedforward")
    assert integration_method(p.case, "rigid_feedforward") == "dop853"  # where exprb43 is worse (docs/speed.md)
    assert "exprb43" in log_settings(p)["integrator"]
    run = simulate(p, 0.5)
    assert run.completed and run.peak_deviation_m > 0.0
