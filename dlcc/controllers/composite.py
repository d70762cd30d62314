"""Two-time-scale composite control: the joint PD+ law as the slow part, fast damping of the link vibration.

τ = τ_s + τ_f
τ_s = M_θθ(θ_d) θ̈_d + M_θb ẍ_b + h_θ(θ_d, θ̇_d)|_{δ=0} − K_p (θ − θ_d) − K_d (θ̇ − θ̇_d)   (:mod:`joint_pd`)
τ_f,j = k_f,j δ̇_j   (δ_j: deflection of link j's tip from its clamped tangent, from a tip camera or a
                     strain-gauge reconstruction)

This is the structure of the composite control of the singular-perturbation model of a flexible
arm (Siciliano & Book, Int. J. Robotics Research 7(4), 1988): a slow control of the rigid arm (here
the rigid inverse dynamics of the desired motion with a decentralized, collocated joint PD, so no
flexible model, nothing that a coarser model or another plant gets wrong) plus a fast control that
damps the flexural rates. Unlike eq. 9 it does not force θ ≡ θ_d exactly, which is what excites the
unmodelled modes; unlike :mod:`dlcc.controllers.joint_pd` it damps the links instead of leaving them
to the joint loop. The PD is joint-local so that a servo drive can run it at its own rate (on
MuJoCo it is the actuator's bias, see :mod:`mujoco_sim.simulate`). The tip-rate feedback is *not*
collocated with the torque: on MuJoCo it is fragile on cases 2 and 3 (``docs/controllers.md``).

Fast gain. With the joint loop slow, a torque change Δτ_j first accelerates joint j by Δτ_j / J_j,
and the hub acceleration drives link j's first clamped mode (tip-normalised shape φ, modal mass
m_1 = φᵀ M_ff φ, coupling s = M_θf φ) with the modal force −s Δθ̈_j. So Δτ_j = k_f δ̇_j adds the modal
damping c = s k_f / J_j, and the damping ratio ``flexural_damping_ratio`` ζ_f asks for
k_f = 2 ζ_f m_1 ω_1 J_j / s (ω_1 the mode's frequency, all at the path's start with the case's initial
payload). Positive feedback of the *relative* tip rate is the damping sign: the tip lags the hub.
The sensor is not collocated with the torque, so ζ_f is kept moderate (default 0.2); the tests check
boundedness on a finer plant and on MuJoCo (case 1).

Slow gains (``[control]``, ``type = "composite"``): K_p = J ω², K_d = 2 ζ J ω per joint as in
:mod:`dlcc.controllers.joint_pd` (same ``bandwidth_hz``, default from the arm, and ``damping_ratio``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import Field
from scipy.linalg import eigh

from dlcc.controllers import joint_pd
from dlcc.controllers.base import rigid_configuration, tip_index
from dlcc.controllers.law import COMPOSITE, ControlLaw
from fem_model.arm import ArmModel
from fem_model.dynamics import mass_matrix

if TYPE_CHECKING:
    from dlcc.problem import Problem

NAME = "composite"


class Spec(joint_pd.Spec):
    """The joint PD's bandwidth and damping, and the damping ratio asked of each link's first mode."""

    type: Literal["composite"] = NAME
    flexural_damping_ratio: float = Field(
        0.2, ge=0.0, lt=1.0, description="damping ratio asked of each link's first clamped mode [-]")


def flexural_rate_gain(problem: Problem, damping_ratio: float) -> np.ndarray:
    """k_f of each joint [N·s] for a first-mode damping ratio ``damping_ratio`` (module docstring)."""
    arm = problem.arm_with_payload(problem.case.dlcc.initial_payload_kg)
    m = mass_matrix(arm, rigid_configuration(problem, arm))
    k = arm.stiffness_matrix()
    out = np.empty(arm.n_links)
    for j in range(arm.n_links):
        fl = np.arange(arm.link_flex_slice(j).start, arm.link_flex_slice(j).stop)
        w2, vec = eigh(k[np.ix_(fl, fl)], m[np.ix_(fl, fl)])
        phi = vec[:, 0] / vec[-2, 0]  # tip displacement = 1 (the last node's displacement is fl[-2])
        modal_mass = float(phi @ m[np.ix_(fl, fl)] @ phi)
        coupling = float(m[arm.theta_index[j], fl] @ phi)
        inertia = float(m[arm.theta_index[j], arm.theta_index[j]])
        out[j] = 2.0 * damping_ratio * modal_mass * np.sqrt(w2[0]) * inertia / coupling
    return out


def gains(problem: Problem, spec: Spec) -> dict:
    """Joint PD gains (as :func:`dlcc.controllers.joint_pd.gains`) and k_f per joint [N·s]."""
    return {**joint_pd.gains(problem, spec), "flexural_damping_ratio": spec.flexural_damping_ratio,
            "flexural_rate_gain_n_s": flexural_rate_gain(problem, spec.flexural_damping_ratio).tolist()}


def make_law(problem: Problem, spec: Spec, plant: ArmModel, controller_payload: np.ndarray) -> ControlLaw:
    g = gains(problem, spec)
    return ControlLaw(COMPOSITE, np.array(g["stiffness_nm_rad"]), np.array(g["damping_nm_s_rad"]),
                      np.array(g["flexural_rate_gain_n_s"]), tip_index(plant), controller_payload, False)
