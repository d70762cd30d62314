"""Which right-hand side a run evaluates, and the kernels compiled once for each.

The closed loop has three right-hand sides with one signature (:data:`RATES`, from :mod:`dlcc.control`): the
paper's law on its own model (:func:`dlcc.control.linearized_rate`), a law on the measured joint state
(:func:`dlcc.control.measured_rate`), and the generic one (:func:`dlcc.control.system_rate`). :func:`rate_kind`
says which a run evaluates; :class:`ByRateKind` compiles a kernel that evaluates the arm (an integrator, the
output samples, a Jacobian) once for each, so that a kernel takes in the right-hand side its runs call and no
other (docs/speed.md, "Kernels compiled for each right-hand side").
"""

from __future__ import annotations

import threading
import types
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit

from dlcc.control import linearized_rate, measured_rate, system_rate
from dlcc.controllers.law import FEEDBACK_LINEARIZATION, JOINT_PD

#: What the integrators call at their stages (:func:`rate_kind`): :func:`system_rate`, :func:`linearized_rate` or
#: :func:`measured_rate`.
RATE_SYSTEM, RATE_LINEARIZED, RATE_MEASURED = 0, 1, 2


@njit(cache=True, error_model="numpy")
def rate_kind(mode, law):
    """Which right-hand side :func:`system_rate` in ``mode`` is, for the integrators to call it directly
    (:func:`linearized_rate` on why): the closed loop (mode 0) under the paper's law on its own model
    (RATE_LINEARIZED) or under a measured-state law (RATE_MEASURED), and the rigid feed-forward (mode 1),
    which is :func:`measured_rate` under the zero-gain joint PD it runs with (``dlcc.simulation.run_law``);
    RATE_SYSTEM for the rest (the paper's law told another payload, the finite-element feed-forward).

    Each kernel that evaluates the rate (the integrators, :func:`dlcc.integrator.closed_loop_outputs`,
    :func:`flexural_jacobian`) is compiled once per kind (:class:`ByRateKind`), with that kind's right-hand side
    only.
    """
    if mode == 1:  # MODES["rigid_feedforward"]: τ = τ_rigid(t), measured_rate's torque when its PD is zero
        idle = law.kind == JOINT_PD and np.all(law.kp == 0.0) and np.all(law.kd == 0.0)
        return RATE_MEASURED if idle else RATE_SYSTEM
    if mode != 0:  # 0: MODES["closed_loop"]
        return RATE_SYSTEM
    if law.kind != FEEDBACK_LINEARIZATION:
        return RATE_MEASURED
    return RATE_LINEARIZED if law.matched else RATE_SYSTEM


#: The closed loop's right-hand sides by kind (:func:`rate_kind`), all with :func:`system_rate`'s signature.
RATES = (system_rate, linearized_rate, measured_rate)
RATE_NAMES = ("system", "linearized", "measured")

#: What a kernel template (:class:`ByRateKind`) calls at each evaluation of the arm: each kernel made from it calls
#: its own kind's right-hand side of :data:`RATES` instead. As a module name, the generic one.
stage_rate = system_rate


class ByRateKind:
    """A compiled kernel made once for each right-hand side kind (:data:`RATE_SYSTEM`, :data:`RATE_LINEARIZED`,
    :data:`RATE_MEASURED`) it evaluates.

    ``template`` is a plain Python function that evaluates the arm through the global name ``stage_rate``. The
    kernel of a kind is ``template``'s code with that name bound to the kind's right-hand side (:data:`RATES`)
    and every other family it names bound to that family's kernel of the same kind, compiled by numba as
    ``@njit(cache=True, error_model="numpy", nogil=True)`` under its own name (``<template>__<kind>``, so each
    kind is cached apart). A kernel that branched on the kind at run time compiled all three right-hand sides into
    every call site (each inlines the dynamics kernel): the paper's law's first run compiled in 97 s, 86 s of it
    the exponential integrator, against 40 s with its own right-hand side alone (measured side by side). And each
    call is the right-hand side's own, not through an inlined wrapper, whose copies of the model's structures
    numba reference-counts at every call (DOPRI5 under the joint PD 12 % slower, measured). A kind's kernel is made
    on its first use, then compiled or loaded from the cache on its first call. Calling the family calls the
    kernel of ``rate_kind(mode, law)`` (about 2 µs), ``mode`` being the kernel's first argument and ``law`` the one
    at ``law_arg``.
    """

    def __init__(self, template: Callable[..., Any], law_arg: int) -> None:
        self._template = template
        self._law_arg = law_arg
        self._kernels: dict[int, Any] = {}
        self._lock = threading.Lock()

    def kernel(self, kind: int):
        """The compiled kernel of right-hand side ``kind``."""
        found = self._kernels.get(kind)
        if found is None:
            with self._lock:
                found = self._kernels.get(kind)
                if found is None:
                    found = self._kernels[kind] = _kernel_of(self._template, kind)
        return found

    def __call__(self, *args):
        return self.kernel(int(rate_kind(args[0], args[self._law_arg])))(*args)


def _kernel_of(template: Callable[..., Any], kind: int):
    """``template`` compiled for right-hand side ``kind`` (:class:`ByRateKind`)."""
    names = dict(template.__globals__)
    names["stage_rate"] = RATES[kind]
    for name in template.__code__.co_names:
        if isinstance(names.get(name), ByRateKind):
            names[name] = names[name].kernel(kind)
    kernel = types.FunctionType(template.__code__, names, template.__name__, template.__defaults__)
    kernel.__qualname__ = f"{template.__qualname__}__{RATE_NAMES[kind]}"
    kernel.__module__, kernel.__doc__ = template.__module__, template.__doc__
    return njit(cache=True, error_model="numpy", nogil=True)(kernel)


def _flexural_jacobian(mode, t, t_ref, y, law, arm, work, fl_state, out):
    """Central-difference Jacobian of the flexural rates with respect to the flexural states, into ``out``.

    ``out[:, k]`` = ∂(dy[fl_state]) / ∂y[fl_state[k]] of :func:`system_rate` at (t, y), with the step
    1e-7 max(1, |y_k|) (:func:`dlcc.internal.internal_dynamics`). Shapes: ``fl_state`` (m,), ``out`` (m, m).
    """
    m = fl_state.shape[0]
    ny = y.shape[0]
    yp = np.empty(ny)
    ym = np.empty(ny)
    dp = np.empty(ny)
    dm = np.empty(ny)
    payload = arm.payload
    for k in range(m):
        col = fl_state[k]
        h = 1e-7 * max(1.0, abs(y[col]))
        yp[:] = y
        ym[:] = y
        yp[col] += h
        ym[col] -= h
        stage_rate(mode, t, t_ref, yp, law, arm, payload, work, dp)
        stage_rate(mode, t, t_ref, ym, law, arm, payload, work, dm)
        for r in range(m):
            out[r, k] = (dp[fl_state[r]] - dm[fl_state[r]]) / (2 * h)


#: :func:`_flexural_jacobian` compiled for each right-hand side kind (:class:`ByRateKind`).
flexural_jacobian = ByRateKind(_flexural_jacobian, law_arg=4)
