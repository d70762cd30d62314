"""Collocated joint PD with feed-forward from the finite-element model's own inverse dynamics.

τ = τ_ff(t) − K_p (θ − θ_d) − K_d (θ̇ − θ̇_d)

τ_ff(t) is the torque with which the controller's finite-element model (the case's elements per
link, carrying the payload the controller is told) follows θ_d *exactly*: the paper's eq. 9 on its
own model, where θ ≡ θ_d and the link deflections obey the internal dynamics of eq. 12. For a
flexible arm the inverse dynamics of a joint motion is not a function of the reference alone —
the deflections are a state driven by the motion — but with the joints as output it is causal:
the joint output is collocated with the torque, so the internal dynamics are the clamped link
modes, stable (De Luca & Siciliano, "Inversion-based nonlinear control of robot arms with
flexible links", J. Guidance Control Dyn. 16(6), 1993). So the model is integrated once, offline,
along the path, and its torque is stored as a table (at the case's output step, linear between
rows) that the controller plays back with the joint PD of :mod:`dlcc.controllers.joint_pd` on top.

What this buys over :mod:`dlcc.controllers.joint_pd`: the feed-forward contains the flexible
dynamics, so on a plant that is its model the PD sees no error at all and the closed loop *is* the
paper's (the same tip deviation, the same torques, up to the table's interpolation); on another
plant (more elements, MuJoCo, a wrong payload) the feedback is collocated and passive from τ to θ̇
(Paden & Panja, Int. J. Control 47, 1988), so it cannot be destabilised by unmodelled modes, which is
where eq. 9 fails. This is the two-degree-of-freedom structure of model-based feed-forward with
a decentralized joint loop used on flexible arms (e.g. Bayo, J. Robotic Syst. 4(1), 1987, for the
feed-forward of a flexible link; Book, "Controlled motion in an elastic world", 1993).

Gains (``[control]``, ``type = "fe_feedforward_pd"``): the joint PD's, K_p = J ω², K_d = 2 ζ J ω per
joint with the same ``bandwidth_hz`` (default a quarter of the first locked-joint arm mode) and
``damping_ratio`` as :mod:`dlcc.controllers.joint_pd`. The feed-forward has no parameter: it is the
model. Departure: the paper computes eq. 9 on line; here it is computed offline along the reference,
which is the same torque on the model, and the measured state only enters through the PD.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import numpy as np

from dlcc.controllers import feedback_linearization, joint_pd
from dlcc.controllers.law import FE_FEEDFORWARD_PD, ControlLaw
from fem_model.arm import ArmModel, with_payload

if TYPE_CHECKING:
    from dlcc.problem import Problem

NAME = "fe_feedforward_pd"
KIND = FE_FEEDFORWARD_PD  # its compiled law (dlcc.controllers.law)
#: integration method under ``[simulation] method = "auto"``: the exponential method, on every model (since
#: 2026-12-24; DOP853 before). The loop is the paper's closed loop on the controller's model plus the joint PD's
#: stiff collocated gain, and exprb43 integrates both in their linear part: against DOP853 at rtol 1e-10, at their
#: default tolerances, one run on the reduced 4- and 8-element plants of cases 1-3 (m_e and a heavy payload) took
#: 0.17-0.35 of DOP853's time (190,229-264,581 evaluations against 1.45-2.10 million), its peaks within 3e-5 (DOP853:
#: 1e-7); on one element per link with the controller told 20 % too much payload, 0.43-0.55 (peaks within 5e-6 but
#: one torque of case 2 at m_e, 9e-5, where DOP853's is 1e-4 off); on links softened to 45-189 Hz, 0.35-0.80
#: (docs/speed.md, "The finite-element feed-forward on the exponential method"). Its directional-difference
#: increment is the paper's law's 1e-7 s: 1e-4 s, the joint PD's, took 2-3 times the evaluations here.
METHOD = "exprb43"
#: the Runge-Kutta pair below ``EXPONENTIAL_FROM_HZ``, which no model is (a Jacobian the exponential method cannot
#: use falls back to DOP853 for every controller, :func:`dlcc.simulation.simulate`)
RUNGE_KUTTA = "dop853"
#: the exponential method on every model under "auto": no link was too soft for it (above)
EXPONENTIAL_FROM_HZ = 0.0
#: whether the law depends on ``[dlcc] initial_payload_kg``: yes, through the joint PD's gains
#: (:mod:`dlcc.controllers.joint_pd`; :mod:`dlcc.shared_runs`)
USES_INITIAL_PAYLOAD = True


class Spec(joint_pd.Spec):
    """The joint PD's bandwidth and damping; the feed-forward is the case's own finite-element model."""

    type: Literal["fe_feedforward_pd"] = NAME


def gains(problem: Problem, spec: Spec) -> dict:
    """Joint PD gains (as :func:`dlcc.controllers.joint_pd.gains`) and the feed-forward model's size."""
    return {**joint_pd.gains(problem, spec),
            "feedforward_elements_per_link": [s.n_elements for s in problem.arm.links]}


def feedforward_run(problem: Problem, controller_payload: np.ndarray):
    """The controller's model following θ_d under eq. 9: the run whose torque is the feed-forward.

    Parameters
    ----------
    controller_payload : ndarray, shape (2,)
        Payload mass [kg] and rotary inertia [kg·m²] the controller is told.

    Returns
    -------
    dlcc.simulation.SimulationResult
    """
    from dlcc.simulation import simulate  # the simulation builds laws through this package

    model = with_payload(problem.arm, float(controller_payload[0]), float(controller_payload[1]))
    law = feedback_linearization.make_law(problem, feedback_linearization.Spec(), model, model.arrays.payload)
    return simulate(problem, float(controller_payload[0]), arm=model, law=law)


def own_model_run(problem: Problem, payload_kg: float):
    """The closed loop on the plant that is the controller's model, carrying the payload it is told.

    The feed-forward is then exactly the torque with which this plant follows θ_d from the desired
    initial state, so θ ≡ θ_d solves the closed loop with the PD idle, and the solution is unique: the
    run *is* :func:`feedforward_run`, without integrating the stiff PD (tested against the full
    integration, which differs only by the table's interpolation).
    """
    return feedforward_run(problem, problem.arm_with_payload(payload_kg).arrays.payload)


def make_law(problem: Problem, spec: Spec, plant: ArmModel, controller_payload: np.ndarray) -> ControlLaw:
    g = gains(problem, spec)
    run = feedforward_run(problem, controller_payload)
    t = problem.t_s
    end = problem.duration_s if run.completed else float(run.t_s[-1])
    return ControlLaw(FE_FEEDFORWARD_PD, np.array(g["stiffness_nm_rad"]), np.array(g["damping_nm_s_rad"]),
                      np.asarray(controller_payload, dtype=float), False, float(t[0]), float(t[1] - t[0]),
                      np.ascontiguousarray(run.torque_nm), end)
