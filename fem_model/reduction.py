"""Component-mode reduction of a link's finite-element coordinates (Craig–Bampton).

A link meshed with n_e elements has 2 n_e nodal flexural coordinates δ. Its fast
modes set the explicit integrator's step but barely move the tip. The Craig–Bampton
basis keeps the link's *boundary* coordinates, the tip displacement u_L and slope
v'(L) through which the next joint (or the payload) is attached, as physical
coordinates, and replaces the interior nodes by the k lowest *fixed-interface* modes
(the link clamped at both ends):

    δ = T [η_1 … η_k, u_L, v'(L)]ᵀ,   T = [[Φ_k, Ψ], [0, I₂]]

with Ψ = −K_ii⁻¹ K_ib the static constraint modes (the interior's static response
to a unit tip displacement or slope) and Φ_k the mass-normalized fixed-interface
modes (Craig & Bampton, AIAA J. 6 (1968) 1313). The reduced model is the Galerkin
projection of the finite-element one onto T: every shape integral of
:class:`fem_model.beam.LinkIntegrals` is linear or quadratic in δ, so
a → Tᵀa, b → Tᵀb, M_ff → Tᵀ M_ff T, K_ff → Tᵀ K_ff T, and the dynamics kernel runs
unchanged on the reduced coordinates. Because the last two reduced coordinates are
the tip displacement and slope, every consumer that reads a link's tip from its last
two flexural coordinates (divergence check, logs, figures) reads the same quantity.

With k = 0 the basis is the static (Guyan) condensation onto the tip, which for a
uniform beam is the exact cubic cantilever shape, i.e. the one-element model; each
retained mode adds the next fixed-interface shape of the fine mesh. With k = 2 n_e − 2
the basis is square and the model is the full finite-element model in other coordinates.
"""

from __future__ import annotations

import numpy as np

from fem_model.beam import LinkIntegrals, link_integrals
from fem_model.errors import ModelError


def craig_bampton_basis(integrals: LinkIntegrals, n_modes: int) -> np.ndarray:
    """The Craig–Bampton basis T of one link, shape (2 n_e, n_modes + 2).

    Parameters
    ----------
    integrals : LinkIntegrals
        The link's full finite-element integrals (nodal coordinates, tip node last).
    n_modes : int
        Fixed-interface modes kept, 0 ≤ n_modes ≤ 2 n_e − 2.

    Returns
    -------
    ndarray
        Columns: the n_modes mass-normalized fixed-interface modes (lowest first), then the
        constraint modes of the tip displacement and of the tip slope.
    """
    m, k = integrals.mass_matrix, integrals.stiffness_matrix
    nf = m.shape[0]
    n_interior = nf - 2
    if not 0 <= n_modes <= n_interior:
        raise ModelError(f"a link of {nf // 2} element(s) has {n_interior} fixed-interface modes; "
                         f"asked for {n_modes}")
    basis = np.zeros((nf, n_modes + 2))
    basis[n_interior:, n_modes:] = np.eye(2)
    if n_interior == 0:
        return basis
    ii, ib = slice(0, n_interior), slice(n_interior, nf)
    from scipy.linalg import eigh, solve  # here, not at import: a run without reduction never needs scipy

    basis[ii, n_modes:] = -solve(k[ii, ii], k[ii, ib], assume_a="pos")
    if n_modes:
        _, phi = eigh(k[ii, ii], m[ii, ii], subset_by_index=[0, n_modes - 1])
        basis[ii, :n_modes] = phi
    return basis


def fixed_interface_frequencies_hz(integrals: LinkIntegrals) -> np.ndarray:
    """Frequencies [Hz] of the link clamped at both ends (its interior nodes alone), lowest first."""
    m, k = integrals.mass_matrix, integrals.stiffness_matrix
    n_interior = m.shape[0] - 2
    if n_interior == 0:
        return np.zeros(0)
    from scipy.linalg import eigh

    w2 = eigh(k[:n_interior, :n_interior], m[:n_interior, :n_interior], eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * np.pi)


def reduce_integrals(integrals: LinkIntegrals, basis: np.ndarray) -> LinkIntegrals:
    """The link's integrals in the coordinates η of ``basis`` (δ = T η): the Galerkin projection."""
    t = basis
    return LinkIntegrals(
        mass_kg=integrals.mass_kg,
        first_moment_kg_m=integrals.first_moment_kg_m,
        second_moment_kg_m2=integrals.second_moment_kg_m2,
        a=t.T @ integrals.a,
        b=t.T @ integrals.b,
        mass_matrix=_symmetric(t.T @ integrals.mass_matrix @ t),
        stiffness_matrix=_symmetric(t.T @ integrals.stiffness_matrix @ t),
        tip_shape=t.T @ integrals.tip_shape,
        tip_slope_shape=t.T @ integrals.tip_slope_shape,
    )


def _symmetric(a: np.ndarray) -> np.ndarray:
    return 0.5 * (a + a.T)


def modes_below(length_m: float, mass_per_length_kg_m: float, flexural_rigidity_nm2: float, n_elements: int,
                cutoff_hz: float) -> int:
    """How many fixed-interface modes of a uniform link's n_e-element mesh lie below ``cutoff_hz``."""
    integ = link_integrals(length_m, mass_per_length_kg_m, flexural_rigidity_nm2, n_elements)
    return int(np.count_nonzero(fixed_interface_frequencies_hz(integ) < cutoff_hz))
