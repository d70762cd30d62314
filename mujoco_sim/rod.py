"""Single clamped rods in MuJoCo: first natural frequency and static tip deflection.

These measure the MuJoCo rod of one link with the same layout and settings as the arm
(:func:`mujoco_sim.mjcf.cantilever_mjcf`), to compare with Euler–Bernoulli beam theory.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from dlcc.case import LinkSpecModel
from mujoco_sim.mjcf import MujocoSettings, cantilever_mjcf


def _tip_y(model: mujoco.MjModel) -> tuple[int, int]:
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "tip1_y")
    return int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])


def cantilever_frequency_hz(link: LinkSpecModel, settings: MujocoSettings, periods: int = 20) -> float:
    """First clamped–free frequency [Hz] of the link's MuJoCo rod, from free vibration.

    The tip is given a small lateral velocity (1 mm/s: linear range) and the mean period of the
    tip's upward zero crossings over ``periods`` periods is measured, crossings located by linear
    interpolation between steps. The rod's own damping is removed for the measurement.
    """
    link = link.model_copy(update={"damping_stiffness_s": 0.0, "damping_ratio": 0.0})
    model = mujoco.MjModel.from_xml_string(cantilever_mjcf(link, settings))
    data = mujoco.MjData(model)
    qa, da = _tip_y(model)
    data.qvel[da] = 1e-3
    # period estimate from beam theory only sizes the run; the measurement is the zero crossings
    length, rho_a = link.length_m, link.mass_per_length_kg_m
    guess_hz = 1.8751**2 * np.sqrt(link.youngs_modulus_pa * link.area_moment_m4 / (rho_a * length**4)) / (2 * np.pi)
    dt = settings.timestep_s
    n_steps = int((periods + 1.5) / guess_hz / dt)
    y = np.empty(n_steps)
    for k in range(n_steps):
        mujoco.mj_step(model, data)
        y[k] = data.qpos[qa]
    up = np.nonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))[0]
    if len(up) < 3:
        raise RuntimeError(f"the rod did not oscillate: {len(up)} zero crossings in {n_steps} steps")
    t_cross = (up + 1 + (-y[up]) / (y[up + 1] - y[up])) * dt
    return float((len(t_cross) - 1) / (t_cross[-1] - t_cross[0]))


def cantilever_tip_deflection(link: LinkSpecModel, settings: MujocoSettings, force_n: float
                              ) -> tuple[float, float]:
    """Static tip deflection [m] and slope [rad] of the link's rod under a lateral tip force.

    The static state is reached by running with heavy joint damping (the result does not depend
    on the damping or the time step) until the tip speed is below 1e-12 m/s.
    """
    settings = replace(settings, timestep_s=1e-4, control_period_s=1e-4)
    model = mujoco.MjModel.from_xml_string(cantilever_mjcf(link, settings))
    model.dof_damping[:] = 5.0
    data = mujoco.MjData(model)
    data.ctrl[0] = force_n
    qa, da = _tip_y(model)
    jr = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "tip1_r")
    for _ in range(200):
        mujoco.mj_step(model, data, 100)
        if abs(data.qvel[da]) < 1e-12:
            break
    return float(data.qpos[qa]), float(data.qpos[model.jnt_qposadr[jr]])
