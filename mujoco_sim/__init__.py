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


def settings_for(case: Case, segments_per_link: int | None = None, timestep_s: float | None = None,
                 control_period_s: float | None = None, link_model: str | None = None) -> MujocoSettings:
    """MuJoCo settings of a case (its ``[mujoco]`` table), optionally overridden.

    Raises
    ------
    DlccError
        If the result cannot make a model (see :func:`mujoco_sim.mjcf.check_settings`).
    """
    from mujoco_sim.mjcf import check_settings

    spec = case.mujoco
    settings = MujocoSettings(
        segments_per_link=spec.segments_per_link if segments_per_link is None else segments_per_link,
        timestep_s=spec.timestep_s if timestep_s is None else timestep_s,
        control_period_s=spec.control_period_s if control_period_s is None else control_period_s,
        constraint_timeconst_s=spec.constraint_timeconst_s,
        link_model=spec.link_model if link_model is None else link_model,
    )
    check_settings(settings)
    if abs(case.simulation.output_step_s / settings.control_period_s
           - round(case.simulation.output_step_s / settings.control_period_s)) > 1e-6:
        raise DlccError(f"simulation.output_step_s = {case.simulation.output_step_s} s must be a whole multiple of "
                        f"the MuJoCo control period {settings.control_period_s} s")
    return settings
