"""Whether a MuJoCo integrator is stable at a time step for a hinge-chain arm.

``implicitfast`` integrates the hinge springs explicitly (semi-implicit Euler in them), so it is stable
only while the chain's fastest undamped mode satisfies ω h < 2; the fastest mode of a chain of n
segments per link grows like n² (a zig-zag of the shortest segments), so a fine chain needs a short
step. ``discrete`` is implicit in the springs and has no such bound (it damps instead, by about ωh/2).
The fastest mode is computed exactly from the compiled model: the generalized eigenproblem of the
hinge stiffnesses and MuJoCo's joint-space inertia at the initial configuration.
"""

from __future__ import annotations

from functools import lru_cache

import mujoco
import numpy as np
from scipy.linalg import eigh

from dlcc.case import Case
from mujoco_sim.mjcf import MujocoSettings, build_mjcf

#: Largest ω h accepted for ``implicitfast`` (the bound is 2; the margin covers the payload and the pose).
STABLE_OMEGA_H = 1.8


@lru_cache(maxsize=64)
def _fastest_mode_of(xml: str) -> float:
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    stiffness = np.zeros((model.nv, model.nv))
    for j in range(model.njnt):
        if model.jnt_stiffness[j] > 0.0:
            dof = model.jnt_dofadr[j]
            stiffness[dof, dof] = model.jnt_stiffness[j]
    if not stiffness.any():
        return 0.0
    return float(np.sqrt(max(eigh(stiffness, mass, eigvals_only=True).max(), 0.0)))


def fastest_mode_rad_s(case: Case, settings: MujocoSettings) -> float:
    """Circular frequency [rad/s] of the fastest spring mode of the case's MuJoCo arm (initial payload)."""
    return _fastest_mode_of(build_mjcf(case, case.dlcc.initial_payload_kg, settings))


def implicitfast_is_stable(case: Case, settings: MujocoSettings) -> tuple[bool, float]:
    """(ω_max h ≤ :data:`STABLE_OMEGA_H`, ω_max [rad/s]) for the hinge chain of ``settings``."""
    omega = fastest_mode_rad_s(case, settings)
    return omega * settings.timestep_s <= STABLE_OMEGA_H, omega
