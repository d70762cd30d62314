"""Controllers: each is one module with its ``[control]`` table, its gains and its compiled law.

A controller module provides

* ``NAME``, the ``type`` of its ``[control]`` table, and ``KIND``, its compiled law
  (:mod:`dlcc.controllers.law`);
* ``METHOD``, the integrator (``"exprb43"``, ``"dop853"`` or ``"dopri5"``) its closed loop runs with under
  ``[simulation] method = "auto"`` (:func:`dlcc.simulation.integration_method`) where the model is not known, and
  ``RUNGE_KUTTA`` and ``EXPONENTIAL_FROM_HZ``, the choice on a known model: the exponential method where the
  model's fastest clamped–free link mode is at least ``EXPONENTIAL_FROM_HZ``, the Runge–Kutta pair
  ``RUNGE_KUTTA`` (``"dop853"`` or ``"dopri5"``) below; optionally ``DIRECTION_STEP_S``, the exponential method's
  directional-difference increment [s] for its loop (default :data:`dlcc.exponential.DIRECTION_STEP_S`,
  :func:`dlcc.integration_choice.direction_step_s`);
* ``USES_INITIAL_PAYLOAD``, whether the law depends on ``[dlcc] initial_payload_kg`` (drive gains tuned
  for it); if not, designs that differ only in it move alike (:func:`dlcc.shared_runs.case_motion_key`);
* ``Spec``, the pydantic model of that table (defaults derived from the arm where a gain has no
  natural default);
* ``gains(problem, spec) -> dict``, the numbers it will use (for listings, logs and reports);
* ``make_law(problem, spec, plant, controller_payload) -> ControlLaw``, the structure the compiled
  kernels read (:mod:`dlcc.controllers.law`, :func:`dlcc.control.control_torque`).

Adding a controller of the feed-forward + joint PD family (:data:`dlcc.controllers.law.JOINT_PD_KINDS`),
or one whose feed-forward is a table computed in ``make_law``, takes a module here and a line in
:data:`MODULES`; a law with a new compiled structure also takes its branch in
:func:`dlcc.control.control_torque` (numba compiles one dispatch). ``feedback_linearization`` is
the default so that every case reproduces the paper.

A two-time-scale composite law (joint PD plus positive feedback of the tip-deflection rates,
Siciliano & Book 1988) was shipped and withdrawn: its non-collocated fast loop diverged on MuJoCo
on cases 2 and 3 (``docs/controllers.md``).
"""

from __future__ import annotations

from types import ModuleType
from typing import TYPE_CHECKING, Annotated, Any, Union

import numpy as np
from pydantic import Discriminator, Tag

from dlcc.controllers import fe_feedforward_pd, feedback_linearization, joint_pd
from dlcc.controllers.law import JOINT_PD_KINDS, ControlLaw
from dlcc.errors import DlccError

if TYPE_CHECKING:
    from dlcc.problem import Problem
    from fem_model.arm import ArmModel

#: Registered controller modules; the first is the default.
MODULES: tuple[ModuleType, ...] = (feedback_linearization, joint_pd, fe_feedforward_pd)
DEFAULT = MODULES[0].NAME
BY_NAME: dict[str, ModuleType] = {m.NAME: m for m in MODULES}


def _control_tag(v: Any) -> str:
    if isinstance(v, dict):
        return str(v.get("type", DEFAULT))
    return getattr(v, "type", "invalid")


#: The ``[control]`` table of a case: one controller's Spec, chosen by ``type`` (default the paper's).
ControlSpec = Annotated[
    Union[tuple(Annotated[m.Spec, Tag(m.NAME)] for m in MODULES)],  # noqa: UP007 (built from the registry)
    Discriminator(_control_tag, custom_error_type="invalid_controller",
                  custom_error_message="control.type must be one of " + ", ".join(repr(n) for n in BY_NAME)),
]


def module_of(name: str) -> ModuleType:
    """The controller module called ``name`` (ValueError naming the known ones otherwise)."""
    try:
        return BY_NAME[name]
    except KeyError:
        raise DlccError(f"unknown controller {name!r}: choose one of {', '.join(BY_NAME)}") from None


def default_spec(name: str):
    """The ``[control]`` table of controller ``name`` with its default gains."""
    return module_of(name).Spec()


def control_law(problem: Problem, plant: ArmModel, controller_payload_kg: float) -> ControlLaw:
    """The case's controller for one run on ``plant``, its model carrying ``controller_payload_kg``."""
    spec = problem.case.control
    payload = problem.arm_with_payload(controller_payload_kg).arrays.payload
    return module_of(spec.type).make_law(problem, spec, plant, payload)


def own_model_run(problem: Problem, payload_kg: float):
    """The case's closed loop on its own model carrying ``payload_kg``, if the controller knows it without integrating.

    A controller module may define ``own_model_run(problem, payload_kg)`` (the finite-element
    feed-forward law, whose closed loop on its own model is its feed-forward run); otherwise None.
    """
    run = getattr(module_of(problem.case.control.type), "own_model_run", None)
    return None if run is None else run(problem, payload_kg)


def describe(problem: Problem | None = None) -> list[dict]:
    """Every controller: name, summary, parameters (with defaults) and, given a problem, its gains there: the
    case's own ``[control]`` table for the controller it names, the defaults for the others."""
    out = []
    for m in MODULES:
        params = {k: {"default": f.default, "description": f.description or ""}
                  for k, f in m.Spec.model_fields.items() if k != "type"}
        row = {"name": m.NAME, "summary": (m.__doc__ or "").strip().splitlines()[0], "parameters": params,
               "default": m.NAME == DEFAULT}
        if problem is not None:
            own = problem.case.control
            row["gains"] = _plain(m.gains(problem, own if own.type == m.NAME else m.Spec()))
        out.append(row)
    return out


def _plain(d: dict) -> dict:
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in d.items()}


def runs_in_drive(problem: Problem) -> bool:
    """True when the case's controller is a feed-forward + joint PD law (:func:`drive_gains` is not None)."""
    return module_of(problem.case.control.type).KIND in JOINT_PD_KINDS


def drive_gains(law: ControlLaw) -> tuple[np.ndarray, np.ndarray] | None:
    """The joint-local PD of ``law`` that a servo drive runs at its own rate: (K_p, K_d) per joint, or None.

    The feed-forward + joint PD laws are τ = τ_ff(t) − K_p (θ − θ_d) − K_d (θ̇ − θ̇_d) with each joint's
    own encoder; a real drive closes that loop at tens of kHz while the set-point is updated at the
    control period. Run instead at the control period, the derivative term would be unstable
    on an arm without hub inertia (the joint's own high-frequency inertia is that of the link root,
    so K_d T / J_root ≫ 2). Feedback linearization has no such part (its feedback goes through the
    whole model) and returns None.
    """
    if law.kind in JOINT_PD_KINDS:
        return law.kp, law.kd
    return None


def feedforward_failure(law: ControlLaw, problem: Problem) -> str:
    """Why a run under ``law`` stops at ``law.ff_end_s``: its feed-forward model did not complete the path."""
    return (f"the controller's feed-forward ends at t = {law.ff_end_s:.4g} s of {problem.duration_s:.4g} s: its "
            f"finite-element model carrying {law.payload[0]:.4g} kg, following θ_d under eq. 9, diverged or left the "
            "small-deflection range there")
