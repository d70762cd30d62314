"""The immutable problem built once from a case: arm model, reference motion, motors, grid.

Everything that does not change between the simulations of one DLCC study
(no-load run, loaded run, verification, exact search) is computed here once:
the finite-element model, the prescribed base motion and the desired joint
motion sampled on the output grid (which also checks, before any simulation,
that the whole path is reachable and non-singular).
"""

from __future__ import annotations

import json
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from dlcc.case import Case, planar_path, scalar_function
from fem_model.arm import ArmModel, LinkSpec, build_arm, with_payload
from fem_model.inverse_kinematics import (
    ELBOW_SIGN,
    JointReference,
    JointSpaceReference,
    TwoLinkReference,
)
from fem_model.paths import PlanarPath
from fem_model.reduction import modes_below


class ReferenceSegment(NamedTuple):
    """Reference samples on [t_start, t_end] for the integrators of :mod:`dlcc.integrator` (a named tuple: the
    compiled kernels take it as one argument).

    Attributes
    ----------
    t_start_s, t_end_s : float
    t_nodes_s : ndarray, shape (k,)
        Sample times: the output grid inside the segment plus both ends.
    value, rate, accel : ndarray, shape (k, 2 + N)
        Columns [base x, base y, θ1..θN] and their first and second time
        derivatives; the end samples are the one-sided limits inside the segment.
    """

    t_start_s: float
    t_end_s: float
    t_nodes_s: np.ndarray
    value: np.ndarray
    rate: np.ndarray
    accel: np.ndarray


def sample_reference(base: PlanarPath, reference: JointReference, t_s: np.ndarray):
    """Base motion and θ_d at times ``t_s``: arrays (k, 2 + N) of values, rates, accelerations."""
    b = base.at_times(t_s).T
    j = reference.sample(t_s)
    return (np.concatenate([b[:, 0:2], j[:, 0]], axis=1), np.concatenate([b[:, 2:4], j[:, 1]], axis=1),
            np.concatenate([b[:, 4:6], j[:, 2]], axis=1))


def _segments(base: PlanarPath, reference: JointReference, t: np.ndarray, grid: tuple,
              breaks: tuple[float, ...]) -> tuple[ReferenceSegment, ...]:
    """Cut the grid samples at the breakpoints; only the one-sided end samples are evaluated anew."""
    edges = [float(t[0]), *breaks, float(t[-1])]
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        inner = (t > a) & (t < b)
        ends = sample_reference(base, reference, np.array([np.nextafter(a, b), np.nextafter(b, a)]))
        v, r, acc = (np.concatenate([e[:1], g[inner], e[1:]]) for e, g in zip(ends, grid, strict=True))
        nodes = np.concatenate([[a], t[inner], [b]])
        out.append(ReferenceSegment(a, b, nodes, v, r, acc))
    return tuple(out)


@dataclass(frozen=True)
class Problem:
    """One case, ready to simulate.

    Attributes
    ----------
    case : Case
    case_text : str
        The case file as read.
    arm : ArmModel
        The arm without payload.
    base_path : PlanarPath
    end_effector_path : PlanarPath or None
        Desired tip path (None when the case gives joint trajectories).
    reference : JointReference
    stall_torque_nm, speed_coefficient_nm_s_rad : ndarray, shape (N,)
        k1 and k2 of each motor (eq. 14).
    t_s : ndarray, shape (k,)
        Output grid: the paper's "discretised trajectory" points.
    base_ref : ndarray, shape (k, 6)
        Base (x, y, ẋ, ẏ, ẍ, ÿ) on the grid.
    joint_ref : ndarray, shape (k, 3, N)
        θ_d, θ̇_d, θ̈_d on the grid.
    desired_tip_m : ndarray, shape (k, 2)
    breakpoints_s : tuple of float
        Times inside (0, T) where the reference acceleration may jump; the
        integrator restarts there.
    segments : tuple of ReferenceSegment
        The reference sampled for the compiled integrator, one segment between
        consecutive breakpoints.
    component_cutoff_hz : float or None
        The component-mode cut-off the arm's links were reduced with (None: full meshes).
    """

    case: Case
    case_text: str
    arm: ArmModel
    base_path: PlanarPath
    end_effector_path: PlanarPath | None
    reference: JointReference
    stall_torque_nm: np.ndarray
    speed_coefficient_nm_s_rad: np.ndarray
    t_s: np.ndarray = field(repr=False)
    base_ref: np.ndarray = field(repr=False)
    joint_ref: np.ndarray = field(repr=False)
    desired_tip_m: np.ndarray = field(repr=False)
    breakpoints_s: tuple[float, ...] = ()
    segments: tuple[ReferenceSegment, ...] = field(default=(), repr=False)
    component_cutoff_hz: float | None = None

    @property
    def name(self) -> str:
        return self.case.name

    @property
    def duration_s(self) -> float:
        return self.case.path.duration_s

    def reference_rows(self, k: int | None = None) -> np.ndarray:
        """The reference on the first ``k`` output samples (all by default), shape (k, 6 + 3 N).

        Row layout [x, y, ẋ, ẏ, ẍ, ÿ, θ_d, θ̇_d, θ̈_d]: the one the kernels read
        (:func:`dlcc.interpolation.reference_row` produces it between samples).
        """
        k = len(self.t_s) if k is None else k
        return np.concatenate([self.base_ref[:k], self.joint_ref[:k].reshape(k, -1)], axis=1)

    def arm_with_payload(self, payload_kg: float) -> ArmModel:
        """The arm carrying ``payload_kg`` (rotary inertia m k² from the case's gyration radius)."""
        k = self.case.dlcc.payload_gyration_radius_m
        return with_payload(self.arm, payload_kg, payload_kg * k * k)


def effective_cutoff_hz(case: Case, override_hz: float | None = None) -> float | None:
    """The component-mode cut-off in force: the override, else the case's; None (or ``inf``) for full meshes."""
    cutoff = case.simulation.component_cutoff_hz if override_hz is None else override_hz
    return cutoff if cutoff is not None and math.isfinite(cutoff) else None


def link_specs(case: Case, n_elements: int | None = None, component_cutoff_hz: float | None = None
               ) -> list[LinkSpec]:
    """Finite-element link descriptions, optionally overriding every link's element count and the cut-off.

    With a component cut-off (``[simulation] component_cutoff_hz``, or the override; ``inf`` keeps the
    full mesh) each link keeps its fixed-interface modes below it and its tip displacement and slope
    (:mod:`fem_model.reduction`).
    """
    cutoff = effective_cutoff_hz(case, component_cutoff_hz)
    specs = []
    for lk in case.links:
        n_e = n_elements or lk.n_elements
        modes = None
        if cutoff is not None:
            modes = modes_below(lk.length_m, lk.mass_per_length_kg_m, lk.youngs_modulus_pa * lk.area_moment_m4,
                                n_e, cutoff)
        specs.append(LinkSpec(
            length_m=lk.length_m,
            mass_per_length_kg_m=lk.mass_per_length_kg_m,
            youngs_modulus_pa=lk.youngs_modulus_pa,
            area_moment_m4=lk.area_moment_m4,
            n_elements=n_e,
            hub_mass_kg=lk.hub_mass_kg,
            hub_inertia_kg_m2=lk.hub_inertia_kg_m2,
            damping_stiffness_s=lk.damping_stiffness_s,
            damping_ratio=lk.damping_ratio,
            component_modes=modes,
        ))
    return specs


def rigid_tip(base_xy: np.ndarray, theta: np.ndarray, lengths_m: np.ndarray) -> np.ndarray:
    """Rigid-link tip position [m] for joint angles ``theta`` of shape (k, N); returns (k, 2)."""
    phi = np.cumsum(theta, axis=-1)
    return base_xy + np.stack([(lengths_m * np.cos(phi)).sum(-1), (lengths_m * np.sin(phi)).sum(-1)], -1)


def case_arm(case: Case, n_elements: int | None = None, component_cutoff_hz: float | None = None) -> ArmModel:
    """The arm, without payload, of ``case`` with the element-count and cut-off overrides of :func:`build_problem`
    (the model a problem built with them integrates)."""
    return build_arm(link_specs(case, n_elements, component_cutoff_hz), base_mass_kg=case.base.mass_kg)


#: Motions sampled on their output grid, kept for the problems built next (:func:`_sampled_motion`): the designs of
#: a sweep or a reading search that differ in their motors, masses or stiffness but not in their path share one.
#: At most this many, and at most :data:`SAMPLED_MOTIONS_BYTES` of arrays (a 10 s path at the default 0.5 ms
#: output step holds about 2.2 MB), the most recent kept.
SAMPLED_MOTIONS_KEPT = 8
SAMPLED_MOTIONS_BYTES = 64 * 2**20
_sampled_motions: OrderedDict[str, tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray]] = OrderedDict()
_sampled_motions_lock = threading.Lock()


def _sampled_motion(case: Case, base: PlanarPath, end_effector: PlanarPath | None, reference: JointReference,
                    t_s: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """The reference (:func:`sample_reference`) and the desired tip [m] of ``case`` on its output grid ``t_s``
    (read-only arrays).

    The inverse kinematics of a path (7–9 ms at 20,001 samples) was two thirds of building a design's problem in
    case 3's reading search. What they depend on (the path, the link lengths and the output step) is the key of
    the most recent motions kept (:data:`SAMPLED_MOTIONS_KEPT`, :data:`SAMPLED_MOTIONS_BYTES`); a path that is out
    of reach raises each time.
    """
    key = json.dumps([case.path.model_dump(mode="json"), [lk.length_m for lk in case.links],
                      case.simulation.output_step_s], sort_keys=True)
    with _sampled_motions_lock:
        kept = _sampled_motions.get(key)
        if kept is not None:
            _sampled_motions.move_to_end(key)
            return kept
    grid = sample_reference(base, reference, t_s)
    if end_effector is not None:
        desired = end_effector.sample(t_s)[0]
    else:
        lengths = np.array([lk.length_m for lk in case.links])
        desired = rigid_tip(grid[0][:, :2], grid[0][:, 2:], lengths)
    for array in (*grid, desired):
        array.flags.writeable = False
    with _sampled_motions_lock:
        _sampled_motions[key] = (grid, desired)
        while len(_sampled_motions) > 1 and (len(_sampled_motions) > SAMPLED_MOTIONS_KEPT
                                             or _kept_bytes() > SAMPLED_MOTIONS_BYTES):
            _sampled_motions.popitem(last=False)
    return grid, desired


def _kept_bytes() -> int:
    """Bytes of the arrays of the kept sampled motions."""
    return sum(a.nbytes for grid, desired in _sampled_motions.values() for a in (*grid, desired))


def build_problem(case: Case, case_text: str = "", n_elements: int | None = None,
                  component_cutoff_hz: float | None = None) -> Problem:
    """Build the problem of a validated case.

    Parameters
    ----------
    case : Case
    case_text : str
        The TOML text (kept for logs).
    n_elements : int, optional
        Override the number of finite elements of every link.
    component_cutoff_hz : float, optional
        Override the case's component-mode cut-off [Hz] (:func:`link_specs`; ``inf``: no reduction).

    Raises
    ------
    UnreachablePathError, SingularConfigurationError
        If the desired path leaves the workspace or crosses a singularity.
    """
    duration = case.path.duration_s
    arm = case_arm(case, n_elements, component_cutoff_hz)
    base = planar_path(case.path.base, duration)
    ee = planar_path(case.path.end_effector, duration) if case.path.end_effector is not None else None
    if ee is not None:
        reference: JointReference = TwoLinkReference(
            base, ee, case.links[0].length_m, case.links[1].length_m, ELBOW_SIGN[case.path.elbow])
    else:
        reference = JointSpaceReference(tuple(scalar_function(f) for f in case.path.joints))
    step = case.simulation.output_step_s
    n_out = max(2, int(round(duration / step)) + 1)
    t = np.linspace(0.0, duration, n_out)
    grid, desired = _sampled_motion(case, base, ee, reference, t)  # raises on an unreachable or singular point
    base_arr = np.concatenate([g[:, :2] for g in grid], axis=1)
    joint_ref = np.stack([g[:, 2:] for g in grid], axis=1)
    desired = desired.copy()  # each problem owns its arrays, writable (the kept ones are shared and read-only)
    breaks = tuple(b for b in reference.breakpoints() if 0.0 < b < duration)
    k1 = np.array([lk.motor.stall_torque_nm for lk in case.links])
    k2 = np.array([lk.motor.speed_coefficient_nm_s_rad for lk in case.links])
    segments = _segments(base, reference, t, grid, breaks)
    return Problem(case, case_text, arm, base, ee, reference, k1, k2, t, base_arr, joint_ref,
                   desired, breaks, segments, effective_cutoff_hz(case, component_cutoff_hz))
