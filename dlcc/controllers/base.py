"""What every controller module provides, and the arm quantities their default gains derive from."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from dlcc.case_table import CaseTable
from fem_model.arm import ArmModel
from fem_model.dynamics import mass_matrix
from fem_model.modes import locked_joint_frequencies_hz

if TYPE_CHECKING:  # the problem is built from a case, whose schema holds the controllers' tables
    from dlcc.problem import Problem


class ControllerSpec(CaseTable):
    """Base of every controller's ``[control]`` table: unknown keys are errors, values are final, a number is a
    number, no inf / nan (:class:`dlcc.case_table.CaseTable`)."""


def rigid_configuration(problem: Problem, arm: ArmModel, sample: int = 0) -> np.ndarray:
    """q on the reference at output sample ``sample`` with the links undeformed, shape (n_q,)."""
    q = np.zeros(arm.n_q)
    q[0:2] = problem.base_ref[sample, 0:2]
    q[arm.theta_index] = problem.joint_ref[sample, 0]
    return q


def joint_inertia_kg_m2(problem: Problem, payload_kg: float) -> np.ndarray:
    """Rigid inertia each joint sees with the others locked, M_θiθi at the path's start, shape (N,).

    The finite-element model with δ = 0 is exactly the rigid arm with the same distributed mass,
    hubs and payload, so this is the diagonal of the rigid arm's joint-space inertia.
    """
    arm = problem.arm_with_payload(payload_kg)
    m = mass_matrix(arm, rigid_configuration(problem, arm))
    return np.diag(m)[arm.theta_index].copy()


def first_arm_mode_hz(problem: Problem, payload_kg: float) -> float:
    """Lowest natural frequency of the arm with base and joints locked at the path's start [Hz]."""
    arm = problem.arm_with_payload(payload_kg)
    return float(locked_joint_frequencies_hz(arm, rigid_configuration(problem, arm))[0])


#: Default closed-loop joint bandwidth as a fraction of the first locked-joint arm mode. A joint loop
#: well below the first flexible mode leaves that mode to the structure (two-time-scale separation,
#: Siciliano & Book 1988; Book, "Controlled motion in an elastic world", 1993, rule of thumb ≤ 1/3).
BANDWIDTH_FRACTION = 0.25


def default_bandwidth_hz(problem: Problem) -> float:
    """:data:`BANDWIDTH_FRACTION` × the first arm mode with the case's initial payload [Hz]."""
    return BANDWIDTH_FRACTION * first_arm_mode_hz(problem, problem.case.dlcc.initial_payload_kg)


def omega(bandwidth_hz: float) -> float:
    return 2.0 * math.pi * bandwidth_hz
