"""Single clamped rods in MuJoCo: first natural frequency and static tip deflection.

These measure the MuJoCo rod of one link with the same layout and settings as the arm
(:func:`mujoco_sim.mjcf.cantilever_mjcf`), to compare with Euler–Bernoulli beam theory.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from dlcc.case import LinkSpecModel
from dlcc.errors import DlccError
from fem_model.modes import first_clamped_free_frequency_hz
from mujoco_sim.mjcf import MujocoSettings, cantilever_mjcf
from mujoco_sim.model import keep_mujoco_log_on_console

keep_mujoco_log_on_console()


def _tip(data: mujoco.MjData, site: int) -> tuple[float, float]:
    """Lateral tip position [m] and tip slope [rad] of the cantilever (clamped along x at the origin)."""
    xmat = data.site_xmat[site]
    return float(data.site_xpos[site][1]), float(np.arctan2(xmat[3], xmat[0]))


def cantilever_frequency_hz(link: LinkSpecModel, settings: MujocoSettings, periods: int = 20) -> float:
    """First clamped–free frequency [Hz] of the link's MuJoCo rod, from free vibration.

    The tip is given a small lateral velocity (1 mm/s: linear range) and the mean period of the
    tip's upward zero crossings over ``periods`` periods is measured, crossings located by linear
    interpolation between steps. The rod's own damping is removed for the measurement.
    """
    link = link.model_copy(update={"damping_stiffness_s": 0.0, "damping_ratio": 0.0})
    model = mujoco.MjModel.from_xml_string(cantilever_mjcf(link, settings))
    data = mujoco.MjData(model)
    site = model.site("tip").id
    data.qvel[:] = _tip_velocity_mode(model, data, site, 1e-3)
    # period estimate from beam theory only sizes the run; the measurement is the zero crossings
    length, rho_a = link.length_m, link.mass_per_length_kg_m
    guess_hz = first_clamped_free_frequency_hz(length, rho_a, link.youngs_modulus_pa * link.area_moment_m4)
    dt = settings.timestep_s
    n_steps = int((periods + 1.5) / guess_hz / dt)
    y = np.empty(n_steps)
    for k in range(n_steps):
        mujoco.mj_step(model, data)
        mujoco.mj_kinematics(model, data)
        y[k] = _tip(data, site)[0]
    up = np.nonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))[0]
    if len(up) < 3:
        raise DlccError(f"the rod did not oscillate: {len(up)} zero crossings in {n_steps} steps")
    t_cross = (up + 1 + (-y[up]) / (y[up + 1] - y[up])) * dt
    return float((len(t_cross) - 1) / (t_cross[-1] - t_cross[0]))


def cantilever_tip_deflection(link: LinkSpecModel, settings: MujocoSettings, force_n: float
                              ) -> tuple[float, float]:
    """Static tip deflection [m] and slope [rad] of the link's rod under a lateral tip force.

    The static state is reached by running with heavy joint damping (the result does not depend
    on the damping or the time step) until the tip speed is below 1e-12 m/s.
    """
    settings = replace(settings, timestep_s=1e-4, control_period_s=1e-4, integrator="discrete")  # stable at any h
    model = mujoco.MjModel.from_xml_string(cantilever_mjcf(link, settings))
    model.dof_damping[:] = 5.0
    data = mujoco.MjData(model)
    data.ctrl[0] = force_n
    for _ in range(2000):
        mujoco.mj_step(model, data, 100)
        if np.abs(data.qvel).max() < 1e-12:
            break
    mujoco.mj_kinematics(model, data)
    return _tip(data, model.site("tip").id)


def _tip_velocity_mode(model: mujoco.MjModel, data: mujoco.MjData, site: int, speed_m_s: float) -> np.ndarray:
    """Joint velocities giving the tip a lateral speed ``speed_m_s`` (minimum norm: an impulse at the tip)."""
    mujoco.mj_forward(model, data)
    jac = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jac, None, site)
    return np.linalg.pinv(jac[1:2]) @ np.array([speed_m_s])
