"""MuJoCo cross-check of the analytic model (issue 3).

Each case is rebuilt in MuJoCo (>= 4.0) with 1D flex rod links (:mod:`mujoco_sim.mjcf`),
compiled once per payload (:mod:`mujoco_sim.model`) and driven by the same
feedback-linearization controller or by a replayed torque history
(:mod:`mujoco_sim.simulate`). :mod:`mujoco_sim.validate` compares the two engines.
"""

from __future__ import annotations

from dlcc.case import Case
from mujoco_sim.mjcf import MujocoSettings


def settings_for(case: Case, segments_per_link: int | None = None, timestep_s: float | None = None,
                 control_period_s: float | None = None) -> MujocoSettings:
    """MuJoCo settings of a case (its ``[mujoco]`` table), optionally overridden."""
    spec = case.mujoco
    return MujocoSettings(
        segments_per_link=segments_per_link or spec.segments_per_link,
        timestep_s=timestep_s or spec.timestep_s,
        control_period_s=control_period_s or spec.control_period_s,
        constraint_timeconst_s=spec.constraint_timeconst_s,
    )
