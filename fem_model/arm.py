"""The immutable finite-element model of a planar flexible-link arm on a moving base.

Generalized coordinates (paper section 2-1, generalized to N links and n_e
elements per link, and to a base moving in x and y)::

    q = [x0, y0, θ1, δ1 (2 n_e1 dofs), θ2, δ2, ..., θN, δN]

x0, y0 [m] are the base position (prescribed), θi [rad] the joint angles and δi
the flexural dofs of link i (node displacement [m] and slope [rad], node by
node, see :mod:`fem_model.beam`). For two links with one element each this is
the paper's q = [x0 θ1 u3 u4 θ2 w3 w4] with y0 added.

A link may instead carry its Craig–Bampton coordinates (:mod:`fem_model.reduction`,
``LinkSpec.component_modes``): k fixed-interface mode amplitudes, then its tip
displacement and slope. Either way the last two flexural dofs of a link are its tip
displacement [m] and slope [rad], and :meth:`ArmModel.nodal_flexural` gives the
nodal dofs of its mesh.

Joint i+1 sits on the deformed tip of link i and its housing rotates with that
tip's slope, so the direction of link i+1 is φ_{i+1} = φ_i + v_i'(L_i) + θ_{i+1}.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np

from fem_model.beam import LinkIntegrals, link_integrals
from fem_model.errors import ModelError
from fem_model.reduction import craig_bampton_basis, reduce_integrals


@dataclass(frozen=True)
class LinkSpec:
    """Physical description of one uniform flexible link.

    Attributes
    ----------
    length_m : float
        Link length L [m].
    mass_per_length_kg_m : float
        ρA [kg/m].
    youngs_modulus_pa : float
        E [Pa].
    area_moment_m4 : float
        Second moment of area I [m⁴] about the bending axis (normal to the plane).
    n_elements : int
        Number of Euler–Bernoulli elements (the paper uses 1).
    hub_mass_kg : float
        Point mass at this link's joint (motor), located on the joint axis.
    hub_inertia_kg_m2 : float
        Rotary inertia at this link's joint, rotating with the link's root frame.
    damping_stiffness_s : float
        Stiffness-proportional structural damping β [s]: C = β K.
    damping_ratio : float
        Modal damping ratio ζ of every clamped–free mode of the link.
    component_modes : int or None
        Keep this many fixed-interface modes of the link's mesh with its tip displacement and slope
        (Craig–Bampton, :mod:`fem_model.reduction`; 0 ≤ k ≤ 2 n_e − 2); None keeps all 2 n_e
        nodal coordinates.
    """

    length_m: float
    mass_per_length_kg_m: float
    youngs_modulus_pa: float
    area_moment_m4: float
    n_elements: int = 1
    hub_mass_kg: float = 0.0
    hub_inertia_kg_m2: float = 0.0
    damping_stiffness_s: float = 0.0
    damping_ratio: float = 0.0
    component_modes: int | None = None

    @property
    def n_flex(self) -> int:
        """Flexural coordinates of the link in the model: 2 n_e, or k + 2 when reduced."""
        return 2 * self.n_elements if self.component_modes is None else self.component_modes + 2

    @property
    def flexural_rigidity_nm2(self) -> float:
        """EI [N·m²]."""
        return self.youngs_modulus_pa * self.area_moment_m4


def link_damping(spec: LinkSpec, integ: LinkIntegrals) -> np.ndarray:
    """Damping matrix of one link, shape (nf, nf) [N·s/m, ...].

    C = β K + M Φ diag(2 ζ ω_k) Φᵀ M, with Φ the mass-normalized clamped–free
    modes of the link (Φᵀ M Φ = I), so each mode gets ratio ζ on top of β K.
    """
    c = spec.damping_stiffness_s * integ.stiffness_matrix
    if spec.damping_ratio > 0.0:
        from scipy.linalg import eigh

        w2, phi = eigh(integ.stiffness_matrix, integ.mass_matrix)
        omega = np.sqrt(np.clip(w2, 0.0, None))
        mp = integ.mass_matrix @ phi
        c = c + mp @ np.diag(2.0 * spec.damping_ratio * omega) @ mp.T
    return c


class ArmArrays(NamedTuple):
    """The arm as the compiled kernels read it: one read-only array per quantity.

    numba passes a named tuple of arrays as one argument, so every kernel takes the whole arm as
    ``arm`` and reads the fields by name. Per link i, with nf_i flexural dofs (padded to the largest):

    Attributes
    ----------
    link_scalars : ndarray, shape (N, 6)
        [L, m, S1, J, hub mass, hub inertia] (:class:`fem_model.beam.LinkIntegrals`, :class:`LinkSpec`).
    shape_a, shape_b : ndarray, shape (N, nf_max)
        ∫ ρA N dx and ∫ ρA x N dx.
    mass_ff, stiffness_ff, damping_ff : ndarray, shape (N, nf_max, nf_max)
        Flexural mass, stiffness and damping matrices.
    tip_shape, slope_shape : ndarray, shape (N, nf_max)
        Tip deflection and tip slope as linear forms of the link's flexural dofs.
    n_flex : ndarray of int, shape (N,)
    theta_index : ndarray of int, shape (N,)
        Index of θi in q.
    flex_start : ndarray of int, shape (N,)
        Index of link i's first flexural dof in q (``ArmModel.flex_index``).
    flexural_index : ndarray of int, shape (n_f,)
        Indices of all flexural dofs in q, the paper's q_f (``ArmModel.flexural_index``).
    payload : ndarray, shape (2,)
        Payload mass [kg] and rotary inertia [kg·m²] at the last tip.
    """

    link_scalars: np.ndarray
    shape_a: np.ndarray
    shape_b: np.ndarray
    mass_ff: np.ndarray
    stiffness_ff: np.ndarray
    damping_ff: np.ndarray
    tip_shape: np.ndarray
    slope_shape: np.ndarray
    n_flex: np.ndarray
    theta_index: np.ndarray
    flex_start: np.ndarray
    flexural_index: np.ndarray
    payload: np.ndarray


def _read_only(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class ArmModel:
    """Immutable model: link data, payload and the arrays the kernels use.

    Build it with :func:`build_arm`; change the payload with :func:`with_payload`
    (a new model, the old one is untouched).

    Attributes
    ----------
    links : tuple of LinkSpec
    integrals : tuple of LinkIntegrals
        Per link, in the model's flexural coordinates (projected when the link is reduced).
    bases : tuple of ndarray
        Per link, the map T from the model's flexural coordinates to the nodal ones of its
        mesh, δ_nodal = T δ, shape (2 n_e, n_flex) (the identity when not reduced).
    payload_kg : float
        Point mass at the last tip [kg].
    payload_inertia_kg_m2 : float
        Rotary inertia of the payload, rotating with the last tip's slope [kg·m²].
    base_mass_kg : float
        Mass of the base itself; enters only the base force.
    n_q : int
        Number of generalized coordinates (2 base + N joints + flexural dofs).
    theta_index : ndarray of int, shape (N,)
        Index of θi in q.
    flex_index : ndarray of int, shape (N,)
        Index of the first flexural dof of link i in q.
    arrays : ArmArrays
        What the compiled kernels read (read-only).
    """

    links: tuple[LinkSpec, ...]
    integrals: tuple[LinkIntegrals, ...]
    payload_kg: float
    payload_inertia_kg_m2: float
    base_mass_kg: float
    n_q: int
    theta_index: np.ndarray
    flex_index: np.ndarray
    arrays: ArmArrays = field(repr=False)
    bases: tuple[np.ndarray, ...] = field(repr=False, default=())

    @property
    def n_links(self) -> int:
        return len(self.links)

    @property
    def base_index(self) -> np.ndarray:
        """Indices of x0, y0 in q."""
        return np.array([0, 1])

    @property
    def joint_index(self) -> np.ndarray:
        """Indices of θ1..θN in q."""
        return self.theta_index

    @property
    def flexural_index(self) -> np.ndarray:
        """Indices of all flexural dofs in q, link by link (the paper's q_f)."""
        return np.concatenate(
            [np.arange(f, f + s.n_flex) for f, s in zip(self.flex_index, self.links)]
        )

    @property
    def actuated_index(self) -> np.ndarray:
        """Indices of the unprescribed coordinates q' = [θ1, δ1, θ2, ...] (paper eq. 4)."""
        return np.arange(2, self.n_q)

    def link_flex_slice(self, i: int) -> slice:
        """Slice of link i's flexural dofs in q."""
        f = int(self.flex_index[i])
        return slice(f, f + self.links[i].n_flex)

    def nodal_flexural(self, i: int, delta: np.ndarray) -> np.ndarray:
        """Nodal flexural dofs of link i's mesh from its model coordinates ``delta``, shape (..., 2 n_e)."""
        return np.asarray(delta, dtype=float) @ self.bases[i].T

    def stiffness_matrix(self) -> np.ndarray:
        """Global stiffness K, shape (n_q, n_q), zero on base and joint rows."""
        k = np.zeros((self.n_q, self.n_q))
        for i, integ in enumerate(self.integrals):
            s = self.link_flex_slice(i)
            k[s, s] = integ.stiffness_matrix
        return k


def _pack(
    links: tuple[LinkSpec, ...],
    integrals: tuple[LinkIntegrals, ...],
    payload_kg: float,
    payload_inertia_kg_m2: float,
    theta_index: np.ndarray,
    flex_index: np.ndarray,
) -> ArmArrays:
    n = len(links)
    nf = np.array([s.n_flex for s in links], dtype=np.int64)
    nfmax = int(nf.max())
    scal = np.zeros((n, 6))
    a = np.zeros((n, nfmax))
    b = np.zeros((n, nfmax))
    mff = np.zeros((n, nfmax, nfmax))
    kff = np.zeros((n, nfmax, nfmax))
    cff = np.zeros((n, nfmax, nfmax))
    tip = np.zeros((n, nfmax))
    slope = np.zeros((n, nfmax))
    for i, (s, g) in enumerate(zip(links, integrals)):
        k = nf[i]
        scal[i] = [s.length_m, g.mass_kg, g.first_moment_kg_m, g.second_moment_kg_m2,
                   s.hub_mass_kg, s.hub_inertia_kg_m2]
        a[i, :k] = g.a
        b[i, :k] = g.b
        mff[i, :k, :k] = g.mass_matrix
        kff[i, :k, :k] = g.stiffness_matrix
        cff[i, :k, :k] = link_damping(s, g)
        tip[i, :k] = g.tip_shape
        slope[i, :k] = g.tip_slope_shape
    flex_all = np.concatenate([np.arange(f, f + k) for f, k in zip(flex_index, nf)]).astype(np.int64)
    arrays = (scal, a, b, mff, kff, cff, tip, slope, nf, theta_index.astype(np.int64), flex_index.astype(np.int64),
              flex_all, np.array([payload_kg, payload_inertia_kg_m2]))
    return ArmArrays(*(_read_only(x) for x in arrays))


def build_arm(
    links: list[LinkSpec] | tuple[LinkSpec, ...],
    payload_kg: float = 0.0,
    payload_inertia_kg_m2: float = 0.0,
    base_mass_kg: float = 0.0,
) -> ArmModel:
    """Build the immutable arm model.

    Parameters
    ----------
    links : sequence of LinkSpec
        Links from the base outwards, at least one.
    payload_kg, payload_inertia_kg_m2 : float
        Payload point mass [kg] and rotary inertia [kg·m²] at the last tip.
    base_mass_kg : float
        Base mass [kg] (base force only).

    Returns
    -------
    ArmModel
    """
    links = tuple(links)
    if not links:
        raise ModelError("an arm needs at least one link")
    integrals, bases = [], []
    for s in links:
        full = link_integrals(s.length_m, s.mass_per_length_kg_m, s.flexural_rigidity_nm2, s.n_elements)
        if s.component_modes is None:
            integrals.append(full)
            bases.append(np.eye(2 * s.n_elements))
        else:
            basis = craig_bampton_basis(full, s.component_modes)
            integrals.append(reduce_integrals(full, basis))
            bases.append(basis)
    integrals = tuple(integrals)
    theta_index, flex_index = [], []
    k = 2
    for s in links:
        theta_index.append(k)
        flex_index.append(k + 1)
        k += 1 + s.n_flex
    theta = np.array(theta_index, dtype=np.int64)
    flex = np.array(flex_index, dtype=np.int64)
    arrays = _pack(links, integrals, payload_kg, payload_inertia_kg_m2, theta, flex)
    return ArmModel(links, integrals, float(payload_kg), float(payload_inertia_kg_m2),
                    float(base_mass_kg), k, theta, flex, arrays, tuple(bases))


def with_payload(model: ArmModel, payload_kg: float, payload_inertia_kg_m2: float | None = None) -> ArmModel:
    """Return a copy of ``model`` carrying another payload (the link data is shared)."""
    inertia = model.payload_inertia_kg_m2 if payload_inertia_kg_m2 is None else payload_inertia_kg_m2
    arrays = model.arrays._replace(payload=_read_only(np.array([float(payload_kg), float(inertia)])))
    return replace(model, payload_kg=float(payload_kg), payload_inertia_kg_m2=float(inertia), arrays=arrays)
