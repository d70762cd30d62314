"""Euler–Bernoulli element and link checks against closed forms of beam theory."""

from __future__ import annotations

import numpy as np
import pytest

from fem_model.arm import LinkSpec, build_arm
from fem_model.beam import element_mass_matrix, element_stiffness_matrix, link_integrals
from fem_model.modes import (
    FIRST_CLAMPED_FREE_BETA_L,
    clamped_free_beta_l,
    euler_bernoulli_frequencies_hz,
    first_clamped_free_frequency_hz,
    link_frequencies_hz,
)

RHO_A, EI, L = 0.8, 2.0e11 * 5.5e-8, 1.2


def test_element_matrices_equal_textbook_closed_forms():
    l = 0.37
    m_ref = RHO_A * l / 420 * np.array([[156, 22 * l, 54, -13 * l], [22 * l, 4 * l**2, 13 * l, -3 * l**2],
                                        [54, 13 * l, 156, -22 * l], [-13 * l, -3 * l**2, -22 * l, 4 * l**2]])
    k_ref = EI / l**3 * np.array([[12, 6 * l, -12, 6 * l], [6 * l, 4 * l**2, -6 * l, 2 * l**2],
                                  [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l**2, -6 * l, 4 * l**2]])
    np.testing.assert_allclose(element_mass_matrix(RHO_A, l), m_ref, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(element_stiffness_matrix(EI, l), k_ref, rtol=1e-12, atol=1e-6)


def test_shape_integrals_of_a_link_are_the_rigid_and_flexible_moments():
    g = link_integrals(L, RHO_A, EI, 3)
    # v = x² satisfies the clamp (v = v' = 0 at x = 0) and is represented exactly by Hermite cubics
    x = np.arange(1, 4) * L / 3
    quad = np.empty(6)
    quad[0::2], quad[1::2] = x**2, 2 * x
    assert g.a @ quad == pytest.approx(RHO_A * L**3 / 3, rel=1e-13)  # ∫ρA x² dx
    assert g.b @ quad == pytest.approx(RHO_A * L**4 / 4, rel=1e-13)  # ∫ρA x·x² dx
    assert quad @ g.mass_matrix @ quad == pytest.approx(RHO_A * L**5 / 5, rel=1e-13)  # ∫ρA x⁴ dx
    assert quad @ g.stiffness_matrix @ quad == pytest.approx(4 * EI * L, rel=1e-12)  # ∫EI (v'')² dx
    assert g.mass_kg == pytest.approx(RHO_A * L) and g.second_moment_kg_m2 == pytest.approx(RHO_A * L**3 / 3)


@pytest.mark.parametrize("n_elements", [1, 2, 4, 8])
def test_static_tip_deflection_under_tip_force_and_moment_is_exact(n_elements):
    g = link_integrals(L, RHO_A, EI, n_elements)
    force, moment = 3.0, 2.0
    load = np.zeros(2 * n_elements)
    load[-2], load[-1] = force, moment
    d = np.linalg.solve(g.stiffness_matrix, load)
    # Hermite cubics contain the exact cubic solution: nodal values exact for any mesh
    assert d[-2] == pytest.approx(force * L**3 / (3 * EI) + moment * L**2 / (2 * EI), rel=1e-12)
    assert d[-1] == pytest.approx(force * L**2 / (2 * EI) + moment * L / EI, rel=1e-12)


def test_clamped_free_roots_are_the_euler_bernoulli_values():
    np.testing.assert_allclose(clamped_free_beta_l(4), [1.875104, 4.694091, 7.854757, 10.995541],
                               atol=2e-6)
    # the constant of the cheap first-mode formula (case-file checks) is the root, to the root finder's 1e-14
    assert abs(FIRST_CLAMPED_FREE_BETA_L - clamped_free_beta_l(1)[0]) < 1e-13
    exact_hz = euler_bernoulli_frequencies_hz(L, RHO_A, EI, 1)[0]
    assert first_clamped_free_frequency_hz(L, RHO_A, EI) == pytest.approx(exact_hz, rel=1e-13)


def test_clamped_free_frequencies_converge_to_euler_bernoulli():
    exact = euler_bernoulli_frequencies_hz(L, RHO_A, EI, 3)
    errors = []
    for ne in (1, 2, 4, 8, 16):
        arm = build_arm([LinkSpec(L, RHO_A, 2.0e11, 5.5e-8, n_elements=ne)])
        fe = link_frequencies_hz(arm, 0)
        errors.append(abs(fe[0] - exact[0]) / exact[0])
        if ne >= 4:
            np.testing.assert_array_less(np.abs(fe[:3] - exact) / exact, 0.01 if ne == 4 else 1e-3)
        assert np.all(fe[: min(3, len(fe))] >= exact[: min(3, len(fe))] * (1 - 1e-12))  # Rayleigh–Ritz: upper bounds
    assert errors[0] == pytest.approx(0.00475, abs=5e-5)  # one element: +0.47 % on mode 1
    # Hermite elements converge as h^4 in frequency: each halving divides the error by ~16
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(ratios[1:] > 12)


def test_link_frequencies_are_lapacks_generalized_symmetric_eigenvalues():
    from scipy.linalg import eigh  # LAPACK's dsygv, which link_frequencies_hz replaces by NumPy (no scipy.linalg)

    for ne in (1, 4, 16):
        arm = build_arm([LinkSpec(L, RHO_A, 2.0e11, 5.5e-8, n_elements=ne)])
        g = arm.integrals[0]
        lapack_hz = np.sqrt(eigh(g.stiffness_matrix, g.mass_matrix, eigvals_only=True)) / (2 * np.pi)
        # both backward stable; 16 elements' top mode (κ(M) about 1e3) leaves about 1e-11 relative
        np.testing.assert_allclose(link_frequencies_hz(arm, 0), lapack_hz, rtol=1e-9)


@pytest.mark.parametrize("mu, eta", [(0.5, 0.0), (1.3, 0.02), (0.0, 0.05)])
def test_frequencies_with_tip_mass_and_rotary_inertia_match_the_frequency_equation(mu, eta):
    m_beam = RHO_A * L
    tip_m, tip_j = mu * m_beam, eta * m_beam * L**2
    exact = euler_bernoulli_frequencies_hz(L, RHO_A, EI, 3, tip_m, tip_j)
    arm = build_arm([LinkSpec(L, RHO_A, 2.0e11, 5.5e-8, n_elements=16)], payload_kg=tip_m,
                    payload_inertia_kg_m2=tip_j)
    from fem_model.modes import locked_joint_frequencies_hz

    # one link with its joint locked is the clamped–free beam with the tip mass and inertia: what `dlcc modes`
    # and the controllers' default gains read (16 elements: discretization error < 2e-4)
    fe = locked_joint_frequencies_hz(arm, np.zeros(arm.n_q))[:3]
    np.testing.assert_allclose(fe, exact, rtol=2e-4)
