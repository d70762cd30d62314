"""MuJoCo cross-check of the analytic model (issue 3).

Each case is rebuilt in MuJoCo (>= 4.0) with 1D flex rod links (:mod:`mujoco_sim.mjcf`),
compiled once per payload (:mod:`mujoco_sim.model`) and driven by the same
feedback-linearization controller or by a replayed torque history
(:mod:`mujoco_sim.simulate`). :mod:`mujoco_sim.validate` compares the two engines.
"""

from __future__ import annotations

from dlcc.case import Case
from dlcc.errors import DlccError
from mujoco_sim.mjcf import MujocoSettings

#: Integrator and time step [s] of each link model, and of the hinge chain under either integrator, where the case's
#: ``[mujoco]`` table does not set them (docs/mujoco.md, "Link models, defaults and speed").
LINK_MODEL_DEFAULTS = {"hinge_chain": "implicitfast", "flex": "discrete"}
TIMESTEP_DEFAULTS_S = {("hinge_chain", "implicitfast"): 2.5e-5, ("hinge_chain", "discrete"): 1e-5,
                       ("flex", "discrete"): 2e-5}


def settings_for(case: Case, segments_per_link: int | None = None, timestep_s: float | None = None,
                 control_period_s: float | None = None, link_model: str | None = None,
                 integrator: str | None = None) -> MujocoSettings:
    """MuJoCo settings of a case (its ``[mujoco]`` table), optionally overridden.

    An integrator or time step that neither the arguments nor the case set is the link model's
    default (:data:`LINK_MODEL_DEFAULTS`, :data:`TIMESTEP_DEFAULTS_S`).

    Raises
    ------
    DlccError
        If the result cannot make a model (see :func:`mujoco_sim.mjcf.check_settings`).
    """
    from mujoco_sim.mjcf import check_settings

    spec = case.mujoco
    def first(*values):
        return next((v for v in values if v is not None), None)

    link_model = first(link_model, spec.link_model)
    integrator = first(integrator, spec.integrator, LINK_MODEL_DEFAULTS.get(link_model, "discrete"))
    timestep_s = first(timestep_s, spec.timestep_s, TIMESTEP_DEFAULTS_S.get((link_model, integrator), 1e-5))
    settings = MujocoSettings(
        segments_per_link=spec.segments_per_link if segments_per_link is None else segments_per_link,
        timestep_s=timestep_s,
        control_period_s=spec.control_period_s if control_period_s is None else control_period_s,
        constraint_timeconst_s=spec.constraint_timeconst_s,
        link_model=link_model,
        integrator=integrator,
    )
    check_settings(settings)
    if abs(case.simulation.output_step_s / settings.control_period_s
           - round(case.simulation.output_step_s / settings.control_period_s)) > 1e-6:
        raise DlccError(f"simulation.output_step_s = {case.simulation.output_step_s} s must be a whole multiple of "
                        f"the MuJoCo control period {settings.control_period_s} s")
    return settings
