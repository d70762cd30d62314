"""The compiled form of a controller: one named structure the kernels take.

A controller module (:mod:`dlcc.controllers`) turns its validated ``[control]`` table into a
:class:`ControlLaw` for one run; the kernels (:func:`dlcc.control.control_torque`) read only
this structure, never the case. Gains are per joint so that every controller fits the same
fields; what each field means is the controller's own (its module docstring).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: ``ControlLaw.kind`` of each compiled torque law (one branch each in :func:`dlcc.control.control_torque`).
FEEDBACK_LINEARIZATION, JOINT_PD, COMPOSITE = 0, 1, 2


class ControlLaw(NamedTuple):
    """A controller's torque law with its parameters for one run (numba accepts named tuples).

    Attributes
    ----------
    kind : int
        Which law, one of the module constants.
    kp, kd : ndarray, shape (N,)
        Position and rate gains of each joint (units set by the law).
    kf : ndarray, shape (N,)
        Gain on each link's tip-deflection rate [N·s] (composite law; 0 elsewhere).
    tip_index : ndarray of int, shape (N,)
        Index in q of each link's tip deflection (the sensor of ``kf``).
    payload : ndarray, shape (2,)
        Payload mass [kg] and rotary inertia [kg·m²] the controller's model assumes.
    matched : bool
        True when ``payload`` is the plant's payload (feedback linearization then needs one model
        evaluation instead of two).
    """

    kind: int
    kp: np.ndarray
    kd: np.ndarray
    kf: np.ndarray
    tip_index: np.ndarray
    payload: np.ndarray
    matched: bool
