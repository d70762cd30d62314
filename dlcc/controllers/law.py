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
FEEDBACK_LINEARIZATION, JOINT_PD, FE_FEEDFORWARD_PD = 0, 1, 2

#: Laws made of a feed-forward torque known in advance plus a joint-local PD on each joint's own
#: encoder: a servo drive runs such a law by itself (:func:`dlcc.controllers.drive_gains`).
JOINT_PD_KINDS = (JOINT_PD, FE_FEEDFORWARD_PD)


class ControlLaw(NamedTuple):
    """A controller's torque law with its parameters for one run (numba accepts named tuples).

    Attributes
    ----------
    kind : int
        Which law, one of the module constants.
    kp, kd : ndarray, shape (N,)
        Position and rate gains of each joint (units set by the law).
    payload : ndarray, shape (2,)
        Payload mass [kg] and rotary inertia [kg·m²] the controller's model assumes.
    matched : bool
        True when ``payload`` is the plant's payload (feedback linearization then needs one model
        evaluation instead of two).
    ff_t0_s, ff_dt_s : float
        Time of the first row of ``ff_torque_nm`` and the spacing of its rows [s].
    ff_torque_nm : ndarray, shape (k, N)
        Feed-forward torque table, interpolated linearly in time (finite-element feed-forward
        law; a 2-row table of zeros elsewhere).
    ff_end_s : float
        Last instant the table is valid [s]: where its model run ended (the path's duration
        when it completed, ``inf`` for laws without a table).
    """

    kind: int
    kp: np.ndarray
    kd: np.ndarray
    payload: np.ndarray
    matched: bool
    ff_t0_s: float
    ff_dt_s: float
    ff_torque_nm: np.ndarray
    ff_end_s: float


def without_table(kind: int, kp: np.ndarray, kd: np.ndarray, payload: np.ndarray, matched: bool) -> ControlLaw:
    """A law that needs no feed-forward table (the table fields hold a 2-row table of zeros)."""
    return ControlLaw(kind, np.asarray(kp, dtype=float), np.asarray(kd, dtype=float),
                      np.asarray(payload, dtype=float), bool(matched), 0.0, 1.0, np.zeros((2, len(kp))), np.inf)
