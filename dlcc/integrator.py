"""Compiled time integration of the closed loop.

scipy's integrators call the right-hand side through the interpreter at every
stage; for this problem (tens of thousands of stages per run, each a few
microseconds of compiled work) that overhead dominated by an order of
magnitude. So the loop runs in numba:

* two embedded Runge–Kutta pairs (``[simulation] method``), both checked
  against scipy's DOP853 in the tests:

  - ``dop853`` (the default), Dormand–Prince 8(5,3) (Hairer's DOP853, §II.5;
    :mod:`dlcc.dop853_tableau`). At the same accuracy of C, the peak
    deviation and the peak torques it needs 22–39 % fewer right-hand sides
    than DOPRI5 on the shipped cases, at one element per link and on the
    reduced 8-element model, counting its dense output's, now not spent
    (``benchmarks/bench.py --convergence``, docs/speed.md). Its step grows
    by the largest error norm of the last three accepted steps, not of the
    last alone: 15–28 % fewer evaluations at one element per link, at
    about the same accuracy (:func:`dop853`);
  - ``dopri5``, the Dormand–Prince 5(4) pair with its 4th-order dense output
    (the tableau of scipy's ``RK45``, §II.4) and the PI step-size control of
    Hairer–Wanner's DOPRI5 code (β = 0.04, no growth right after a rejected
    step), which keeps the step steady where stability, not accuracy, limits
    it (12 % fewer evaluations at 4 elements per link);

* DOP853's output times by quintic Hermite interpolation from the step's ends
  (:mod:`dlcc.interpolation`; no evaluation; DOP853's 7th-order dense output
  cost 12–17 % of a run's at one element per link), within the step's own
  error (docs/speed.md);
* the reference (base motion and θ_d) between its samples by quintic Hermite
  interpolation of (f, ḟ, f̈) sampled from the analytic paths. Its error is
  O(h⁶) in f and O(h⁴) in f̈ — about 1e-10 relative at the 0.5 ms default
  spacing for the paper's paths (tested). Samples sit on both sides of every
  time where the reference acceleration jumps, and integration restarts there.

Both loops release the GIL (``nogil``), so a run log can be encoded in another
thread while the next simulation runs (:mod:`dlcc.log.writer`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from dlcc import dop853_tableau as _dop853
from dlcc.control import make_work
from dlcc.dopri5_tableau import A as _A
from dlcc.dopri5_tableau import B as _B
from dlcc.dopri5_tableau import C as _C
from dlcc.dopri5_tableau import E as _E
from dlcc.dopri5_tableau import P as _P
from dlcc.interpolation import hermite_outputs, reference_row
from dlcc.rate_kinds import ByRateKind, stage_rate


class StepControl(NamedTuple):
    """Options of the integrators (:func:`dopri5`, :func:`dop853`): error tolerances, a step cap, the divergence check.

    Attributes
    ----------
    rtol, atol : float
        Relative and absolute tolerance of the local error (scipy's RMS norm).
    max_steps : int
        Accepted steps before the run is stopped (reported, not hung).
    tip_state_index : ndarray of int, shape (N,)
        Positions in the state y of each link's tip deflection.
    tip_limit_m : ndarray, shape (N,)
        Divergence threshold of each tip deflection [m] (the small-deflection range).
    direction_step_s : float
        The exponential method's directional-difference increment for w [s] (the controller module's
        ``DIRECTION_STEP_S``, :mod:`dlcc.exponential`); the Runge–Kutta pairs do not read it.
    """

    rtol: float
    atol: float
    max_steps: int
    tip_state_index: np.ndarray
    tip_limit_m: np.ndarray
    direction_step_s: float


class Outputs(NamedTuple):
    """Signals at the output samples, filled by :func:`closed_loop_outputs`; k samples, n coordinates, N joints.

    q, qd, qdd (k, n); tau (k, N) [N·m]; tip (k, 2) [m]; force (k, 2) [N] (the base force).
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    tip: np.ndarray
    force: np.ndarray

class Carry(NamedTuple):
    """What an integrator carries from one call to the next, so that a segment integrated in several calls
    (:func:`dlcc.simulation.simulate` judging a run as it goes) takes the same steps, to the bit, as in one.

    Attributes
    ----------
    values : ndarray, shape (10 + ny²,)
        At the ``CARRY_*`` positions: the time reached [s], the next step [s], the previous accepted error norm
        (DOPRI5's PI control, DOP853's and exprb43's window) and the one before it (the windows), whether the last
        step was rejected, the accepted steps, whether the integration has started (0: start at the segment's
        start, as a fresh call), the output samples filled, and
        ``pause_at``: the call returns (status STATUS_DONE, before ``t_end``) after the first accepted step
        with at least that many output samples filled (more than the output times: never); then, for
        :func:`dlcc.exponential.exprb43`, the time [s] at which its linear part L was last computed and (from
        ``CARRY_LINEAR``, ny² entries, row by row) L itself, whose eigenbasis it recomputes on resuming.
    rate : ndarray, shape (ny,)
        The state's rate at the time reached (first same as last).
    """

    values: np.ndarray
    rate: np.ndarray


(CARRY_T, CARRY_H, CARRY_ERR_OLD, CARRY_REJECTED, CARRY_STEPS, CARRY_STARTED, CARRY_FILLED, CARRY_PAUSE_AT,
 CARRY_ERR_OLDER, CARRY_T_LINEAR, CARRY_LINEAR) = range(11)


def new_carry(ny: int, pause_at: int) -> Carry:
    """A :class:`Carry` for a fresh segment of a state of ``ny`` entries that pauses at ``pause_at`` samples."""
    values = np.zeros(CARRY_LINEAR + ny * ny)
    values[CARRY_PAUSE_AT] = pause_at
    return Carry(values, np.zeros(ny))


#: status codes of the integrators (:func:`dopri5`, :func:`dop853`, :func:`dlcc.exponential.exprb43`; the last
#: only from exprb43: its linear part's eigenbasis too ill-conditioned to integrate with)
STATUS_DONE, STATUS_DIVERGED, STATUS_STEP_TOO_SMALL, STATUS_TOO_MANY_STEPS, STATUS_ILL_CONDITIONED = 0, 1, 2, 3, 4
#: the smallest step [s] of every integrator, per second of its segment's end time (at least 1 s): a step below
#: 1e-14 max(1, t_end) stops the run with ``STATUS_STEP_TOO_SMALL`` (it would no longer move t in double precision)
H_MIN_PER_S = 1e-14

#: what a run log records as the integrator of each method
METHOD_LABELS = {"dopri5": "Dormand-Prince 5(4), compiled, dense output",
                 "dop853": "Dormand-Prince 8(5,3) (DOP853), compiled, quintic Hermite output",
                 "exprb43": "exponential Rosenbrock exprb43, linear part frozen 20 ms, compiled, quadrature output"}


def _integrate_dopri5(mode, y0, segment, t_end, t_out, options, law, arm, y_out, carry):
    """Integrate the arm under torque source ``mode`` from ``segment.t_start_s`` to ``t_end`` with DOPRI5.

    Parameters
    ----------
    mode : int
        Torque source, see :data:`dlcc.control.MODES`.
    y0 : ndarray, shape (ny,)
        State at the segment's start: [q', q̇'] (twice that, nominal then plant, in mode 2).
    segment : ReferenceSegment
        Reference samples covering [t_start, t_end] (:class:`dlcc.problem.ReferenceSegment`).
    t_end : float
        Stop time [s], at most ``segment.t_end_s``.
    t_out : ndarray, shape (m,)
        Output times in (t_start, t_end], increasing.
    options : StepControl
    law : ControlLaw
    arm : ArmArrays
        The plant (:attr:`fem_model.arm.ArmModel.arrays`).
    y_out : ndarray, shape (m, ny)
        Output states at t_out.
    carry : Carry
        Where a call before this one on the segment stopped (a fresh one: :func:`new_carry`), updated on return
        when the call pauses or reaches ``t_end``; its ``pause_at`` sets where the call pauses.

    Returns
    -------
    status : int
        One of STATUS_*.
    n_filled : int
        Rows of y_out written (by this call and the ones before it on the segment).
    t_reached : float
    y_reached : ndarray, shape (ny,)
    n_rhs : int
    """
    rtol, atol, max_steps = options.rtol, options.atol, options.max_steps
    tip_state_idx, tip_limit_m = options.tip_state_index, options.tip_limit_m
    ny = y0.shape[0]
    work, interp, t_ref, y_new, y_tmp = step_scratch(arm, ny)
    k_st = np.empty((7, ny))
    y = y0.copy()
    t_start = segment.t_start_s
    payload = arm.payload  # every evaluation: stage_rate of this kernel's kind (dlcc.rate_kinds.ByRateKind)
    h_min = H_MIN_PER_S * max(1.0, abs(t_end))
    m_out = t_out.shape[0]
    pause_at = carry.values[CARRY_PAUSE_AT]
    if carry.values[CARRY_STARTED] == 0.0:
        t = t_start
        reference_row(t, segment, interp, t_ref)
        stage_rate(mode, t, t_ref, y, law, arm, payload, work, k_st[0])  # k_st[0]: the rate at t (FSAL)
        n_rhs = 1
        h = min(1e-4, t_end - t_start)
        i_out = 0
        steps = 0
        err_old = 1e-4  # previous accepted error norm (PI step control)
        rejected_last = False
    else:  # where the call before stopped
        t, h, i_out, steps, err_old, _, rejected_last = resume_carry(carry, k_st[0])
        n_rhs = 0
    while t < t_end:
        stop = step_guard(steps, max_steps, h, h_min)
        if stop >= 0:
            return stop, i_out, t, y, n_rhs
        if t + h > t_end:
            h = t_end - t
        for s in range(1, 6):
            _stage_state(y, h, _A[s], k_st, s, y_tmp)
            reference_row(t + _C[s] * h, segment, interp, t_ref)
            stage_rate(mode, t + _C[s] * h, t_ref, y_tmp, law, arm, payload, work, k_st[s])
        for c in range(ny):
            acc = 0.0
            for r in range(6):
                acc += _B[r] * k_st[r, c]
            y_new[c] = y[c] + h * acc
        t_new = t + h if t + h < t_end else t_end
        reference_row(t_new, segment, interp, t_ref)
        stage_rate(mode, t_new, t_ref, y_new, law, arm, payload, work, k_st[6])
        n_rhs += 6
        err = 0.0
        finite = True
        for c in range(ny):
            e = 0.0
            for r in range(7):
                e += _E[r] * k_st[r, c]
            sc = atol + rtol * max(abs(y[c]), abs(y_new[c]))
            v = h * e / sc
            err += v * v
            if not np.isfinite(y_new[c]):
                finite = False
        err = np.sqrt(err / ny) if finite else np.inf
        if err <= 1.0:
            # dense output for the output times inside (t, t_new]
            while i_out < m_out and t_out[i_out] <= t_new:
                th = (t_out[i_out] - t) / h
                for c in range(ny):
                    acc = 0.0
                    for r in range(7):
                        kr = k_st[r, c]
                        acc += kr * th * (_P[r, 0] + th * (_P[r, 1] + th * (_P[r, 2] + th * _P[r, 3])))
                    y_out[i_out, c] = y[c] + h * acc
                i_out += 1
            t = t_new
            y[:] = y_new
            k_st[0] = k_st[6]  # first same as last
            steps += 1
            if beyond_small_deflection(y, tip_state_idx, tip_limit_m):
                return STATUS_DIVERGED, i_out, t, y, n_rhs
            # PI step control (Hairer-Wanner's DOPRI5, beta = 0.04): smooth at the stability boundary
            factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** -0.17 * err_old ** 0.04)
            if rejected_last:
                factor = min(factor, 1.0)
            rejected_last = False
            err_old = max(err, 1e-4)
            h *= max(0.2, factor)
            if i_out >= pause_at:
                break
        else:
            h *= max(0.2, 0.9 * err ** -0.2) if np.isfinite(err) else 0.2
            rejected_last = True
    pause_carry(carry, t, h, i_out, steps, err_old, 0.0, rejected_last, k_st[0])
    return STATUS_DONE, i_out, t, y, n_rhs


#: :func:`_integrate_dopri5` compiled for each right-hand side kind (:class:`dlcc.rate_kinds.ByRateKind`).
dopri5 = ByRateKind(_integrate_dopri5, law_arg=6)


def _integrate_dop853(mode, y0, segment, t_end, t_out, options, law, arm, y_out, carry):
    """Integrate the arm as :func:`dopri5` does, with Dormand–Prince's 8(5,3) pair (Hairer's DOP853).

    12 evaluations per step (11 stages and the FSAL rate at the step's end); the local error is
    Hairer's blend of the 5th- and 3rd-order estimators (as scipy's ``DOP853``). After an accepted step the
    step is multiplied by 0.9 e^(−1/8) within [0.2, 10], e the largest error norm of the last three accepted
    steps of the segment (scipy's and Hairer's take this step's alone), with no growth right after a rejected
    step; after a rejected one by 0.9 err^(−1/8), at least 0.2. Where the ringing of the model's top mode sets
    the step (one element per link), the error norm at a fixed step swings by a factor up to 40 with the
    mode's phase, and growing on its low values made a third of the attempted steps fail (docs/speed.md).

    The output times inside an accepted step come from the step's ends by quintic Hermite interpolation
    (:func:`dlcc.interpolation.hermite_outputs`), not from DOP853's 7th-order dense output, which costs three
    more evaluations on every step that holds an output time and, on the reduced 8-element model of case 2, put
    the torques 4 times further from the converged ones (docs/speed.md).
    Parameters and returns: :func:`dopri5`.
    """
    a_tab, b_tab, c_tab, e3_tab, e5_tab = _dop853.A, _dop853.B, _dop853.C, _dop853.E3, _dop853.E5
    n_st = _dop853.N_STAGES
    rtol, atol, max_steps = options.rtol, options.atol, options.max_steps
    tip_state_idx, tip_limit_m = options.tip_state_index, options.tip_limit_m
    ny = y0.shape[0]
    work, interp, t_ref, y_new, y_tmp = step_scratch(arm, ny)
    k_st = np.empty((n_st + 1, ny))  # rows 0..11 the stages, 12 the FSAL rate at the step's end
    m_half = arm.theta_index.shape[0] + arm.flexural_index.shape[0]  # coordinates of a block [q', q̇'] of y
    y = y0.copy()
    t_start = segment.t_start_s
    payload = arm.payload  # as in dopri5
    h_min = H_MIN_PER_S * max(1.0, abs(t_end))
    pause_at = carry.values[CARRY_PAUSE_AT]
    if carry.values[CARRY_STARTED] == 0.0:
        t = t_start
        reference_row(t, segment, interp, t_ref)
        stage_rate(mode, t, t_ref, y, law, arm, payload, work, k_st[0])
        n_rhs = 1
        h = min(1e-4, t_end - t_start)
        i_out = 0
        steps = 0
        err_old = err_older = 0.0  # the error norms of the two accepted steps before (none yet)
        rejected_last = False
    else:  # where the call before stopped
        t, h, i_out, steps, err_old, err_older, rejected_last = resume_carry(carry, k_st[0])
        n_rhs = 0
    while t < t_end:
        stop = step_guard(steps, max_steps, h, h_min)
        if stop >= 0:
            return stop, i_out, t, y, n_rhs
        if t + h > t_end:
            h = t_end - t
        for s in range(1, n_st):
            _stage_state(y, h, a_tab[s], k_st, s, y_tmp)
            reference_row(t + c_tab[s] * h, segment, interp, t_ref)
            stage_rate(mode, t + c_tab[s] * h, t_ref, y_tmp, law, arm, payload, work, k_st[s])
        for c in range(ny):
            acc = 0.0
            for r in range(n_st):
                acc += b_tab[r] * k_st[r, c]
            y_new[c] = y[c] + h * acc
        t_new = t + h if t + h < t_end else t_end
        reference_row(t_new, segment, interp, t_ref)
        stage_rate(mode, t_new, t_ref, y_new, law, arm, payload, work, k_st[n_st])
        n_rhs += n_st
        err5 = 0.0
        err3 = 0.0
        finite = True
        for c in range(ny):
            e5 = 0.0
            e3 = 0.0
            for r in range(n_st + 1):
                e5 += e5_tab[r] * k_st[r, c]
                e3 += e3_tab[r] * k_st[r, c]
            sc = atol + rtol * max(abs(y[c]), abs(y_new[c]))
            err5 += (e5 / sc) ** 2
            err3 += (e3 / sc) ** 2
            if not (np.isfinite(y_new[c]) and np.isfinite(k_st[n_st, c])):  # the end rate: the outputs' too
                finite = False
        if not finite:
            err = np.inf
        elif err5 == 0.0 and err3 == 0.0:
            err = 0.0
        else:
            err = h * err5 / np.sqrt((err5 + 0.01 * err3) * ny)
        if err <= 1.0:
            i_out = hermite_outputs(y, y_new, k_st[0], k_st[n_st], t, t_new, t_out, i_out, y_out, m_half)
            t = t_new
            y[:] = y_new
            k_st[0] = k_st[n_st]  # first same as last
            steps += 1
            if beyond_small_deflection(y, tip_state_idx, tip_limit_m):
                return STATUS_DIVERGED, i_out, t, y, n_rhs
            h *= window_growth(err, err_old, err_older, rejected_last, 0.125, 10.0)
            err_older, err_old = err_old, err
            rejected_last = False
            if i_out >= pause_at:
                break
        else:
            h *= max(0.2, 0.9 * err ** -0.125) if np.isfinite(err) else 0.2
            rejected_last = True
    pause_carry(carry, t, h, i_out, steps, err_old, err_older, rejected_last, k_st[0])
    return STATUS_DONE, i_out, t, y, n_rhs


#: :func:`_integrate_dop853` compiled for each right-hand side kind (:class:`dlcc.rate_kinds.ByRateKind`).
dop853 = ByRateKind(_integrate_dop853, law_arg=6)


@njit(cache=True, error_model="numpy", inline="always")
def step_scratch(arm, ny):
    """Scratch of an integrator: the arm's :class:`dlcc.control.Work`, the reference interpolation's rows
    (3, 2 + N) and row (6 + 3 N), and two states (ny) for the step's result and a stage's argument."""
    n_j = arm.theta_index.shape[0]
    return (make_work(2 + n_j + arm.flexural_index.shape[0]), np.empty((3, 2 + n_j)), np.empty(6 + 3 * n_j),
            np.empty(ny), np.empty(ny))


@njit(cache=True, error_model="numpy", inline="always")
def resume_carry(carry, rate):
    """(t, h, samples filled, steps, previous error norm, the one before it, last step rejected) where a call
    stopped; ``rate`` gets the state's rate there."""
    v = carry.values
    rate[:] = carry.rate
    return (v[CARRY_T], v[CARRY_H], int(v[CARRY_FILLED]), int(v[CARRY_STEPS]), v[CARRY_ERR_OLD],
            v[CARRY_ERR_OLDER], v[CARRY_REJECTED] != 0.0)


@njit(cache=True, error_model="numpy", inline="always")
def pause_carry(carry, t, h, filled, steps, err_old, err_older, rejected, rate):
    """Keep in ``carry`` what the next call on the segment resumes from (:func:`resume_carry`)."""
    v = carry.values
    v[CARRY_T] = t
    v[CARRY_H] = h
    v[CARRY_FILLED] = filled
    v[CARRY_STEPS] = steps
    v[CARRY_ERR_OLD] = err_old
    v[CARRY_ERR_OLDER] = err_older
    v[CARRY_REJECTED] = 1.0 if rejected else 0.0
    v[CARRY_STARTED] = 1.0
    carry.rate[:] = rate


@njit(cache=True, error_model="numpy", inline="always")
def window_growth(err, err_old, err_older, rejected_last, exponent, max_factor):
    """The factor by which an accepted step grows: 0.9 e^(−exponent) within [0.2, ``max_factor``], e the largest
    error norm of this step and the two accepted before it (``err_old``, ``err_older``), at most 1 right after a
    rejected step (:func:`dop853`, with exponent 1/8, and :func:`dlcc.exponential.exprb43`, 1/4)."""
    e_window = max(err, err_old, err_older)
    factor = max_factor if e_window == 0.0 else min(max_factor, 0.9 * e_window ** -exponent)
    if rejected_last:
        factor = min(factor, 1.0)
    return max(0.2, factor)


@njit(cache=True, error_model="numpy", inline="always")
def step_guard(steps, max_steps, h, h_min):
    """The status that stops a run before its next step (too many steps, a vanished step), else −1."""
    if steps >= max_steps:
        return STATUS_TOO_MANY_STEPS
    if h < h_min:
        return STATUS_STEP_TOO_SMALL
    return -1


@njit(cache=True, error_model="numpy", inline="always")
def beyond_small_deflection(y, tip_state_idx, tip_limit_m):
    """A link tip deflected beyond its divergence threshold (the state positions ``tip_state_idx``)."""
    for li in range(tip_state_idx.shape[0]):
        if abs(y[tip_state_idx[li]]) > tip_limit_m[li]:
            return True
    return False


@njit(cache=True, error_model="numpy", inline="always")
def _stage_state(y, h, a_row, k_st, s, out):
    """out = y + h Σ_{r < s} a_row[r] k_st[r]: the state at which stage s is evaluated."""
    for c in range(y.shape[0]):
        acc = 0.0
        for r in range(s):
            acc += a_row[r] * k_st[r, c]
        out[c] = y[c] + h * acc


def _fill_outputs(mode, times, states, t_ref_rows, law, arm, base_mass, out):
    """Fill ``out`` (:class:`Outputs`): τ, q, q̇, q̈, tip position and base force at each output sample.

    ``t_ref_rows[i]`` is the reference row (:func:`reference_row`) at ``times[i]``; ``base_mass`` [kg]
    is the base body's own mass, which enters only the base force.
    """
    n = out.q.shape[1]
    work = make_work(n)
    dy = np.empty(states.shape[1])
    n_j = arm.theta_index.shape[0]
    q, qd, qdd, tau, tip, force = out
    payload = arm.payload
    for i in range(states.shape[0]):
        stage_rate(mode, times[i], t_ref_rows[i], states[i], law, arm, payload, work, dy)
        for c in range(n):  # element by element: no array views made per sample
            q[i, c] = work.q[c]
            qd[i, c] = work.qd[c]
            qdd[i, c] = work.qdd[c]
        for j in range(n_j):
            tau[i, j] = work.tau[j]
        tip[i, 0] = work.ee[0]
        tip[i, 1] = work.ee[1]
        for r in range(2):
            acc = work.bias[r] + base_mass * t_ref_rows[i, 4 + r]
            for c in range(n):
                acc += work.mass[r, c] * work.qdd[c]
            force[i, r] = acc


#: :func:`_fill_outputs` compiled for each right-hand side kind (:class:`dlcc.rate_kinds.ByRateKind`).
closed_loop_outputs = ByRateKind(_fill_outputs, law_arg=4)


#: the integrator kernel of each method name; each is compiled on its first use only
#: The Runge–Kutta pairs by ``[simulation] method`` (all the methods: :data:`dlcc.simulation.INTEGRATORS`).
RUNGE_KUTTA = {"dop853": dop853, "dopri5": dopri5}
