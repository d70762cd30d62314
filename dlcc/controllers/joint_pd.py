"""Collocated joint PD with feed-forward of the rigid arm's inverse dynamics ("PD+").

τ = τ_ff(t) − K_p (θ − θ_d) − K_d (θ̇ − θ̇_d),  τ_ff = M_θθ(θ_d) θ̈_d + M_θb ẍ_b + h_θ(θ_d, θ̇_d)|_{δ=0}

The feed-forward is the rigid-link inverse dynamics of the desired motion with the payload the
controller is told (the finite-element model at δ = 0 is exactly the rigid arm, so no flexible
model is needed); the feedback uses only what every joint has, its encoder angle and rate.
Sensor and actuator are collocated, so the feedback is passive from τ to θ̇: with the base at
rest, dE/dt = θ̇ᵀτ for the flexible arm whatever its discretisation, and a PD loop can only
remove energy (Paden & Panja, Int. J. Control 47, 1988; De Luca & Siciliano, IEEE TRA 9(4),
1993, for flexible links). It cannot go unstable through unmodelled link modes, which is what
makes it the controller that survives a plant other than its own model. What it does not do is
cancel the flexible dynamics: the links ring at their own (pinned-to-clamped) frequencies, excited
by the motion, and the joints lag θ_d by what the rigid feed-forward misses.

Gains (``[control]``, ``type = "joint_pd"``): per joint K_p = J ω², K_d = 2 ζ J ω, with J the rigid
inertia the joint sees at the path's start with the case's initial payload
(:func:`dlcc.controllers.base.joint_inertia_kg_m2`) — gains tuned once for the nominal load, as on
hardware — ω = 2π ``bandwidth_hz`` and ζ = ``damping_ratio`` (default 1, no overshoot). The default
bandwidth is :data:`dlcc.controllers.base.BANDWIDTH_FRACTION` of the first locked-joint arm mode:
a joint loop that much slower than the structure does not couple into its first mode (two-time-scale
separation), and a faster one buys little, since the feed-forward carries the motion.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import Field

from dlcc.controllers.base import ControllerSpec, default_bandwidth_hz, joint_inertia_kg_m2, omega
from dlcc.controllers.law import JOINT_PD, ControlLaw, without_table
from fem_model.arm import ArmModel

if TYPE_CHECKING:
    from dlcc.problem import Problem

NAME = "joint_pd"
KIND = JOINT_PD  # its compiled law (dlcc.controllers.law)
#: integration method under ``[simulation] method = "auto"`` where the model is not known: DOPRI5, as on the case
#: files' one element per link (below). The stiff collocated derivative gain puts fast real eigenvalues in the loop
#: (about −2.4e5 and −1.3e5 s⁻¹ on case 2's reduced 8-element model), so an explicit pair's step is bound by
#: stability on the negative real axis, where DOPRI5 with its PI step control takes 30–50 % fewer evaluations per
#: run than DOP853 (case 2 at 4 elements: 26.8 s against 52.0 s; docs/speed.md)
METHOD = "dopri5"
RUNGE_KUTTA = "dopri5"
#: from this fastest clamped–free link mode [Hz] on, the exponential method, which integrates that gain exactly in
#: its linear part: on the reduced 4- and 8-element models of cases 1–3 (3.3–3.6 kHz) one run took 0.03–0.53 of
#: DOPRI5's time at m_e and at 16 kg, its peaks within 1.3e-4 of DOPRI5's (``python benchmarks/exponential.py
#: --pd``); at one element per link (451–494 Hz) 0.19–1.22, so DOPRI5 stays there. Until its directional-difference
#: increment was raised from 1e-7 to 1e-4 s (``DIRECTION_STEP_S``, below) rounding bound its steps near the
#: capacity (1.9 million evaluations at 16 kg on case 2's reduced 8-element model, against DOPRI5's 1.46 million;
#: 22,723 since), and the joint PD ran DOPRI5 on every mesh (docs/speed.md, "The PD controllers on fine meshes").
EXPONENTIAL_FROM_HZ = 1000.0
#: the exponential method's directional-difference increment [s] for this loop (the paper's law keeps 1e-7 s, where
#: 1e-4 s changes little at the default tolerance and doubles the evaluations at rtol 1e-9; docs/speed.md)
DIRECTION_STEP_S = 1e-4
#: whether the law depends on ``[dlcc] initial_payload_kg``: yes, the gains are tuned for the arm carrying it
#: (the joint inertia and the default bandwidth; :mod:`dlcc.shared_runs`)
USES_INITIAL_PAYLOAD = True


class Spec(ControllerSpec):
    """Joint-loop bandwidth and damping ratio; the gains follow (module docstring)."""

    type: Literal["joint_pd"] = NAME
    bandwidth_hz: float | None = Field(
        None, gt=0.0, description="joint-loop bandwidth [Hz]; default a quarter of the first locked-joint arm mode")
    damping_ratio: float = Field(1.0, gt=0.0, description="damping ratio of the joint loop [-]")


def gains(problem: Problem, spec: Spec) -> dict:
    """K_p [N·m/rad] and K_d [N·m·s/rad] per joint, with the bandwidth they come from."""
    f_hz = spec.bandwidth_hz if spec.bandwidth_hz is not None else default_bandwidth_hz(problem)
    j = joint_inertia_kg_m2(problem, problem.case.dlcc.initial_payload_kg)
    w = omega(f_hz)
    return {"bandwidth_hz": f_hz, "damping_ratio": spec.damping_ratio,
            "stiffness_nm_rad": (j * w * w).tolist(), "damping_nm_s_rad": (2.0 * spec.damping_ratio * j * w).tolist()}


def make_law(problem: Problem, spec: Spec, plant: ArmModel, controller_payload: np.ndarray) -> ControlLaw:
    g = gains(problem, spec)
    return without_table(JOINT_PD, np.array(g["stiffness_nm_rad"]), np.array(g["damping_nm_s_rad"]),
                         controller_payload, False)
