"""Natural frequencies: the arm with its joints locked, and each link as a clamped–free beam."""

from __future__ import annotations

import math

import numpy as np

from fem_model.arm import ArmModel
from fem_model.dynamics import mass_matrix


def locked_joint_frequencies_hz(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """Frequencies [Hz] of the flexural dofs with base and joints locked at ``q``.

    Linearization of eq. 1 about rest at q: M_ff(q) q̈_f + K_ff q_f = 0.
    """
    idx = model.flexural_index
    mff = mass_matrix(model, q)[np.ix_(idx, idx)]
    kff = model.stiffness_matrix()[np.ix_(idx, idx)]
    return _frequencies_hz(kff, mff)


def link_frequencies_hz(model: ArmModel, i: int) -> np.ndarray:
    """Finite-element clamped–free frequencies [Hz] of link ``i`` alone."""
    g = model.integrals[i]
    return _frequencies_hz(g.stiffness_matrix, g.mass_matrix)


def _frequencies_hz(stiffness: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Frequencies [Hz] of K x = ω² M x, ascending, for symmetric K (n, n) and positive definite M (n, n).

    With M = L Lᵀ (Cholesky), ω² are the eigenvalues of L⁻¹ K L⁻ᵀ, as LAPACK's ``dsygv`` computes them. In NumPy
    rather than ``scipy.linalg.eigh`` because a ``dlcc run`` needs nothing else of ``scipy.linalg``, whose import
    costs about 0.2 s (:mod:`fem_model.cython_linalg`).
    """
    lower = np.linalg.cholesky(mass)
    half = np.linalg.solve(lower, stiffness)  # L⁻¹ K
    w2 = np.linalg.eigvalsh(np.linalg.solve(lower, half.T))  # L⁻¹ (L⁻¹ K)ᵀ = L⁻¹ K L⁻ᵀ, K symmetric
    return np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * math.pi)


def clamped_free_beta_l(
    n_modes: int, tip_mass_ratio: float = 0.0, tip_inertia_ratio: float = 0.0
) -> np.ndarray:
    """Roots βL of the Euler–Bernoulli clamped–free frequency equation.

    With a tip mass M_t and tip rotary inertia J_t, μ = M_t / (ρ A L) and
    η = J_t / (ρ A L³); the equation is (Blevins)

        1 + cos x cosh x + μ x (cos x sinh x − sin x cosh x)
          − η x³ (cosh x sin x + sinh x cos x) + μ η x⁴ (1 − cos x cosh x) = 0,

    which reduces to 1 + cos x cosh x = 0 (x = 1.8751, 4.6941, 7.8548, ...) without them.
    ω = (βL)² √(EI / (ρA L⁴)).
    """
    from scipy.optimize import brentq  # here, not at import: a `dlcc run` never needs scipy.optimize

    mu, eta = tip_mass_ratio, tip_inertia_ratio

    def f(x: float) -> float:
        c, s, ch, sh = math.cos(x), math.sin(x), math.cosh(x), math.sinh(x)
        val = 1 + c * ch + mu * x * (c * sh - s * ch) - eta * x**3 * (ch * s + sh * c) \
            + mu * eta * x**4 * (1 - c * ch)
        return val / ch  # scaled: same roots, no overflow

    roots: list[float] = []
    x, step = 1e-3, 0.01
    fx = f(x)
    while len(roots) < n_modes:
        x2 = x + step
        f2 = f(x2)
        if fx == 0.0 or fx * f2 < 0.0:
            roots.append(brentq(f, x, x2, xtol=1e-14))
        x, fx = x2, f2
    return np.array(roots)


#: The first root βL of 1 + cos x cosh x = 0 (:func:`clamped_free_beta_l` without tip mass), to double precision.
FIRST_CLAMPED_FREE_BETA_L = 1.8751040687119611


def first_clamped_free_frequency_hz(length_m: float, mass_per_length_kg_m: float,
                                    flexural_rigidity_nm2: float) -> float:
    """The first clamped–free frequency [Hz] of a uniform Euler–Bernoulli beam, (βL)² √(EI / (ρA L⁴)) / 2π, without
    root finding (for checks that must stay cheap: a case file's validation)."""
    return FIRST_CLAMPED_FREE_BETA_L**2 * math.sqrt(
        flexural_rigidity_nm2 / (mass_per_length_kg_m * length_m**4)) / (2 * math.pi)


def euler_bernoulli_frequencies_hz(length_m: float, mass_per_length_kg_m: float,
                                   flexural_rigidity_nm2: float, n_modes: int,
                                   tip_mass_kg: float = 0.0, tip_inertia_kg_m2: float = 0.0) -> np.ndarray:
    """Exact clamped–free frequencies [Hz] of a uniform beam, optionally with tip mass and inertia."""
    m_beam = mass_per_length_kg_m * length_m
    beta = clamped_free_beta_l(n_modes, tip_mass_kg / m_beam, tip_inertia_kg_m2 / (m_beam * length_m**2))
    return beta**2 * math.sqrt(flexural_rigidity_nm2 / (mass_per_length_kg_m * length_m**4)) / (2 * math.pi)
