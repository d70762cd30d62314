"""Controllers: each is one module with its ``[control]`` table, its gains and its compiled law.

A controller module provides

* ``NAME``, the ``type`` of its ``[control]`` table;
* ``Spec``, the pydantic model of that table (defaults derived from the arm where a gain has no
  natural default);
* ``gains(problem, spec) -> dict``, the numbers it will use (for listings, logs and reports);
* ``make_law(problem, spec, plant, controller_payload) -> ControlLaw``, the structure the compiled
  kernels read (:mod:`dlcc.controllers.law`, :func:`dlcc.control.control_torque`).

Adding a controller: a module here, a line in :data:`MODULES`, and its branch in
:func:`dlcc.control.measured_state_torque` (numba compiles one dispatch, so the law itself is
compiled code there). ``feedback_linearization`` is the default so that every case reproduces the
paper.
"""

from __future__ import annotations

from types import ModuleType
from typing import TYPE_CHECKING, Annotated, Any, Union

import numpy as np
from pydantic import Discriminator, Tag

from dlcc.controllers import composite, feedback_linearization, joint_pd
from dlcc.controllers.law import COMPOSITE, JOINT_PD, ControlLaw

if TYPE_CHECKING:
    from dlcc.problem import Problem
    from fem_model.arm import ArmModel

#: Registered controller modules; the first is the default.
MODULES: tuple[ModuleType, ...] = (feedback_linearization, joint_pd, composite)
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
        raise ValueError(f"unknown controller {name!r}: choose one of {', '.join(BY_NAME)}") from None


def default_spec(name: str):
    """The ``[control]`` table of controller ``name`` with its default gains."""
    return module_of(name).Spec()


def control_law(problem: Problem, plant: ArmModel, controller_payload_kg: float) -> ControlLaw:
    """The case's controller for one run on ``plant``, its model carrying ``controller_payload_kg``."""
    spec = problem.case.control
    payload = problem.arm_with_payload(controller_payload_kg).packed[-1]
    return module_of(spec.type).make_law(problem, spec, plant, payload)


def describe(problem: Problem | None = None) -> list[dict]:
    """Every controller: name, summary, parameters (with defaults) and, given a problem, its gains."""
    out = []
    for m in MODULES:
        params = {k: {"default": f.default, "description": f.description or ""}
                  for k, f in m.Spec.model_fields.items() if k != "type"}
        row = {"name": m.NAME, "summary": (m.__doc__ or "").strip().splitlines()[0], "parameters": params,
               "default": m.NAME == DEFAULT}
        if problem is not None:
            row["gains"] = _plain(m.gains(problem, m.Spec()))
        out.append(row)
    return out


def _plain(d: dict) -> dict:
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in d.items()}


def drive_gains(law: ControlLaw) -> tuple[np.ndarray, np.ndarray] | None:
    """The joint-local PD of ``law`` that a servo drive runs at its own rate: (K_p, K_d) per joint, or None.

    The joint PD and composite laws contain τ = ... − K_p (θ − θ_d) − K_d (θ̇ − θ̇_d) with each joint's
    own encoder; a real drive closes that loop at tens of kHz while the rest of the law is updated
    at the control period. Run instead at the control period, the derivative term would be unstable
    on an arm without hub inertia (the joint's own high-frequency inertia is that of the link root,
    so K_d T / J_root ≫ 2). Feedback linearization has no such part (its feedback goes through the
    whole model) and returns None.
    """
    if law.kind in (JOINT_PD, COMPOSITE):
        return law.kp, law.kd
    return None
