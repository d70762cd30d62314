"""Euler–Bernoulli beam elements with Hermite cubic shape functions.

One flexible link is a clamped–free beam of length ``L`` cut into ``n_e`` equal
elements. Node 0 sits on the joint and is clamped (displacement and slope zero,
the paper's boundary condition that removes u1, u2 and w1, w2), so a link carries
``2 * n_e`` flexural coordinates ordered node by node: transverse displacement
[m], then slope [rad], for nodes 1..n_e. For one element these are the paper's
(u3, u4) and (w3, w4).

Besides the consistent mass and stiffness matrices, the floating-frame
kinetic energy of a moving link (see :mod:`fem_model.dynamics`) needs a handful
of shape integrals. All are computed here once, when the model is built.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fem_model.errors import ModelError

# Gauss–Legendre rule with 4 points integrates polynomials up to degree 7
# exactly: the highest integrand here is N^T N (degree 6).
GAUSS_X, GAUSS_W = np.polynomial.legendre.leggauss(4)


def hermite_shape(xi: np.ndarray, length_m: float) -> np.ndarray:
    """Hermite cubic shape functions of one element.

    Parameters
    ----------
    xi : ndarray, shape (k,)
        Local coordinate s / l in [0, 1].
    length_m : float
        Element length l [m].

    Returns
    -------
    ndarray, shape (k, 4)
        N1..N4 for the dofs (w_a, w'_a, w_b, w'_b) of the element's two nodes.
    """
    xi = np.asarray(xi, dtype=float)
    l = length_m
    return np.stack(
        [
            1 - 3 * xi**2 + 2 * xi**3,
            l * (xi - 2 * xi**2 + xi**3),
            3 * xi**2 - 2 * xi**3,
            l * (-(xi**2) + xi**3),
        ],
        axis=-1,
    )


def hermite_shape_d2(xi: np.ndarray, length_m: float) -> np.ndarray:
    """Second derivative d²N/ds² of the Hermite shape functions, shape (k, 4) [1/m]."""
    xi = np.asarray(xi, dtype=float)
    l = length_m
    return np.stack(
        [
            (-6 + 12 * xi) / l**2,
            (-4 + 6 * xi) / l,
            (6 - 12 * xi) / l**2,
            (-2 + 6 * xi) / l,
        ],
        axis=-1,
    )


def element_mass_matrix(mass_per_length_kg_m: float, length_m: float) -> np.ndarray:
    """Consistent mass matrix ∫ ρA Nᵀ N ds of one element, shape (4, 4) [kg, kg·m, kg·m²]."""
    xi = 0.5 * (GAUSS_X + 1.0)
    w = 0.5 * GAUSS_W * length_m
    n = hermite_shape(xi, length_m)
    return mass_per_length_kg_m * (n.T * w) @ n


def element_stiffness_matrix(flexural_rigidity_nm2: float, length_m: float) -> np.ndarray:
    """Bending stiffness matrix ∫ EI N''ᵀ N'' ds of one element, shape (4, 4) [N/m, N, N·m]."""
    xi = 0.5 * (GAUSS_X + 1.0)
    w = 0.5 * GAUSS_W * length_m
    b = hermite_shape_d2(xi, length_m)
    return flexural_rigidity_nm2 * (b.T * w) @ b


@dataclass(frozen=True)
class LinkIntegrals:
    """Shape integrals of one clamped–free link with ``nf = 2 n_e`` flexural dofs.

    With v(x) = N(x) δ the transverse deflection at abscissa x of the undeformed
    link axis, and ρA the mass per length:

    Attributes
    ----------
    mass_kg : float
        m = ∫ ρA dx.
    first_moment_kg_m : float
        S1 = ∫ ρA x dx.
    second_moment_kg_m2 : float
        J = ∫ ρA x² dx (rigid rotary inertia about the joint).
    a : ndarray, shape (nf,)
        ∫ ρA N dx [kg (per m of δ)], so that ∫ ρA v dx = a·δ.
    b : ndarray, shape (nf,)
        ∫ ρA x N dx, so that ∫ ρA x v dx = b·δ.
    mass_matrix : ndarray, shape (nf, nf)
        Consistent mass ∫ ρA Nᵀ N dx.
    stiffness_matrix : ndarray, shape (nf, nf)
        ∫ EI N''ᵀ N'' dx.
    tip_shape : ndarray, shape (nf,)
        N(L): tip deflection = tip_shape·δ.
    tip_slope_shape : ndarray, shape (nf,)
        N'(L): tip slope = tip_slope_shape·δ.
    """

    mass_kg: float
    first_moment_kg_m: float
    second_moment_kg_m2: float
    a: np.ndarray
    b: np.ndarray
    mass_matrix: np.ndarray
    stiffness_matrix: np.ndarray
    tip_shape: np.ndarray
    tip_slope_shape: np.ndarray


def link_integrals(
    length_m: float,
    mass_per_length_kg_m: float,
    flexural_rigidity_nm2: float,
    n_elements: int,
) -> LinkIntegrals:
    """Assemble the clamped–free link matrices and shape integrals.

    Parameters
    ----------
    length_m, mass_per_length_kg_m, flexural_rigidity_nm2 : float
        L [m], ρA [kg/m] and EI [N·m²] of a uniform link.
    n_elements : int
        Number of equal Euler–Bernoulli elements, ≥ 1.

    Returns
    -------
    LinkIntegrals
    """
    if n_elements < 1:
        raise ModelError(f"n_elements must be >= 1, got {n_elements}")
    ne = n_elements
    le = length_m / ne
    ndof_free = 2 * (ne + 1)
    m_full = np.zeros((ndof_free, ndof_free))
    k_full = np.zeros((ndof_free, ndof_free))
    a_full = np.zeros(ndof_free)
    b_full = np.zeros(ndof_free)
    me = element_mass_matrix(mass_per_length_kg_m, le)
    ke = element_stiffness_matrix(flexural_rigidity_nm2, le)
    xi = 0.5 * (GAUSS_X + 1.0)
    w = 0.5 * GAUSS_W * le
    n_q = hermite_shape(xi, le)
    for e in range(ne):
        sl = slice(2 * e, 2 * e + 4)
        m_full[sl, sl] += me
        k_full[sl, sl] += ke
        x = e * le + xi * le
        a_full[sl] += mass_per_length_kg_m * (w @ n_q)
        b_full[sl] += mass_per_length_kg_m * ((w * x) @ n_q)
    free = slice(2, ndof_free)  # clamp node 0: w(0) = w'(0) = 0
    tip = np.zeros(2 * ne)
    tip[-2] = 1.0
    tip_slope = np.zeros(2 * ne)
    tip_slope[-1] = 1.0
    return LinkIntegrals(
        mass_kg=mass_per_length_kg_m * length_m,
        first_moment_kg_m=mass_per_length_kg_m * length_m**2 / 2.0,
        second_moment_kg_m2=mass_per_length_kg_m * length_m**3 / 3.0,
        a=a_full[free].copy(),
        b=b_full[free].copy(),
        mass_matrix=m_full[free, free].copy(),
        stiffness_matrix=k_full[free, free].copy(),
        tip_shape=tip,
        tip_slope_shape=tip_slope,
    )


def deflection_along(
    delta: np.ndarray, length_m: float, n_elements: int, x_m: np.ndarray
) -> np.ndarray:
    """Transverse deflection v(x) [m] of a link for flexural dofs ``delta``.

    Parameters
    ----------
    delta : ndarray, shape (..., 2 n_e)
        Flexural coordinates of the link (any leading batch shape).
    length_m : float
        Link length [m].
    n_elements : int
        Number of elements.
    x_m : ndarray, shape (k,)
        Abscissae along the undeformed link, in [0, L].

    Returns
    -------
    ndarray, shape (..., k)
    """
    delta = np.asarray(delta, dtype=float)
    le = length_m / n_elements
    x_m = np.clip(np.asarray(x_m, dtype=float), 0.0, length_m)
    e = np.minimum((x_m / le).astype(int), n_elements - 1)
    xi = x_m / le - e
    shape = hermite_shape(xi, le)  # (k, 4)
    full = np.concatenate([np.zeros(delta.shape[:-1] + (2,)), delta], axis=-1)
    idx = 2 * e[:, None] + np.arange(4)[None, :]  # (k, 4)
    return np.einsum("...kj,kj->...k", full[..., idx], shape)
