"""The paper's controller: partial feedback linearization of the joint angles (eqs. 7–10).

τ = G_θ⁻¹ (−F_θ + ν), ν = θ̈_d − λ1 (θ̇ − θ̇_d) − λ2 (θ − θ_d), evaluated on the controller's own
finite-element model at the measured state (all flexural coordinates included) — see
:mod:`dlcc.control`. On its own model it makes θ ≡ θ_d exactly. It needs the full flexural state
and an exact model: with a model coarser than the plant, or on MuJoCo, it is unstable
(``docs/mujoco.md``, ``benchmarks/spillover.py``). It stays the default so that every shipped
case reproduces the paper.

Parameters (``[control]``, ``type = "feedback_linearization"``): ``lambda1`` [1/s] and ``lambda2``
[1/s²] of eq. 10, default the paper's 1.1 and 0.1 (section 3-1).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import Field

from dlcc.controllers.base import ControllerSpec
from dlcc.controllers.law import FEEDBACK_LINEARIZATION, ControlLaw, without_table
from fem_model.arm import ArmModel

if TYPE_CHECKING:
    from dlcc.problem import Problem

NAME = "feedback_linearization"
KIND = FEEDBACK_LINEARIZATION  # its compiled law (dlcc.controllers.law)
#: integration method under ``[simulation] method = "auto"``: the matched loop is accuracy-bound (the undamped
#: link modes must be resolved), which the exponential method integrates exactly in their linear part: at its
#: default rtol 1e-5 it is as accurate as DOP853 at 1e-6 or more, at 0.4-0.8 of its time (docs/speed.md)
METHOD = "exprb43"
#: below this fastest clamped–free link mode [Hz], DOP853 instead (``RUNGE_KUTTA``): the explicit pair's steps follow
#: that mode, the exponential method pays for its Jacobian and eigenbasis every 20 ms whatever the model: on the
#: shipped cases with I varied, one run at m_e under exprb43 takes 0.45–0.95 of DOP853's time at 270–490 Hz,
#: 0.89–1.14 at 190–210 Hz and 1.06–2.3 times it at 45–160 Hz (``python benchmarks/exponential.py --crossover``,
#: docs/speed.md). A sweep over the links' stiffness across it changes method along the sweep.
EXPONENTIAL_FROM_HZ = 200.0
RUNGE_KUTTA = "dop853"
#: whether the law depends on ``[dlcc] initial_payload_kg``: no, eq. 9's model carries each run's payload (or the
#: one it is told) and λ1, λ2 are the case's; designs differing only in m_e run alike (:mod:`dlcc.shared_runs`)
USES_INITIAL_PAYLOAD = False


class Spec(ControllerSpec):
    """Gains of eq. 10; eq. 11 is stable for λ1 > 0 and λ2 > 0."""

    type: Literal["feedback_linearization"] = NAME
    lambda1: float = Field(1.1, gt=0.0, description="gain on the joint-rate error of eq. 10 [1/s]")
    lambda2: float = Field(0.1, gt=0.0, description="gain on the joint-angle error of eq. 10 [1/s²]")


def make_law(problem: Problem, spec: Spec, plant: ArmModel, controller_payload: np.ndarray) -> ControlLaw:
    """ν gains per joint: kd = λ1, kp = λ2 (acceleration level)."""
    n = plant.n_links
    return without_table(FEEDBACK_LINEARIZATION, np.full(n, spec.lambda2), np.full(n, spec.lambda1),
                         controller_payload, bool(np.array_equal(controller_payload, plant.arrays.payload)))


def gains(problem: Problem, spec: Spec) -> dict:
    return {"lambda1_per_s": spec.lambda1, "lambda2_per_s2": spec.lambda2}
