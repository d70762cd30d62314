"""Compiled time integration of the closed loop.

scipy's integrators call the right-hand side through the interpreter at every
stage; for this problem (tens of thousands of stages per run, each a few
microseconds of compiled work) that overhead dominated by an order of
magnitude. So the loop runs in numba:

* the Dormand–Prince 5(4) pair with its 4th-order dense output (the tableau
  of scipy's ``RK45``, Hairer–Nørsett–Wanner §II.4) and the PI step-size
  control of Hairer–Wanner's DOPRI5 code (β = 0.04, no growth right after a
  rejected step), which keeps the step steady where stability, not accuracy,
  limits it (12 % fewer evaluations at 4 elements per link); checked against
  scipy's DOP853 in the tests;
* the reference (base motion and θ_d) between its samples by quintic Hermite
  interpolation of (f, ḟ, f̈) sampled from the analytic paths. Its error is
  O(h⁶) in f and O(h⁴) in f̈ — about 1e-10 relative at the 0.5 ms default
  spacing for the paper's paths (tested). Samples sit on both sides of every
  time where the reference acceleration jumps, and integration restarts there.

Both loops release the GIL (``nogil``), so a run log can be encoded in another
thread while the next simulation runs (:mod:`dlcc.runlog`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from dlcc.control import system_step

_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
])
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])

#: integrate() status codes
STATUS_DONE, STATUS_DIVERGED, STATUS_STEP_TOO_SMALL, STATUS_TOO_MANY_STEPS = 0, 1, 2, 3


@njit(cache=True, error_model="numpy")
def hermite5(t, t_nodes, f0, f1, f2, out):
    """Quintic Hermite interpolation of samples (f, ḟ, f̈) at ``t``.

    Parameters
    ----------
    t : float
    t_nodes : ndarray, shape (k,)
        Increasing sample times (k ≥ 2).
    f0, f1, f2 : ndarray, shape (k, d)
        Values, first and second derivatives at the samples.
    out : ndarray, shape (3, d)
        Output rows f, ḟ, f̈ at t.
    """
    k = t_nodes.shape[0]
    i = np.searchsorted(t_nodes, t) - 1
    if i < 0:
        i = 0
    if i > k - 2:
        i = k - 2
    h = t_nodes[i + 1] - t_nodes[i]
    s = (t - t_nodes[i]) / h
    s2 = s * s
    s3 = s2 * s
    s4 = s3 * s
    s5 = s4 * s
    # basis functions and their s-derivatives
    b0 = 1 - 10 * s3 + 15 * s4 - 6 * s5
    b1 = s - 6 * s3 + 8 * s4 - 3 * s5
    b2 = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5
    b3 = 10 * s3 - 15 * s4 + 6 * s5
    b4 = -4 * s3 + 7 * s4 - 3 * s5
    b5 = 0.5 * s3 - s4 + 0.5 * s5
    d0 = -30 * s2 + 60 * s3 - 30 * s4
    d1 = 1 - 18 * s2 + 32 * s3 - 15 * s4
    d2 = s - 4.5 * s2 + 6 * s3 - 2.5 * s4
    d3 = -d0
    d4 = -12 * s2 + 28 * s3 - 15 * s4
    d5 = 1.5 * s2 - 4 * s3 + 2.5 * s4
    e0 = -60 * s + 180 * s2 - 120 * s3
    e1 = -36 * s + 96 * s2 - 60 * s3
    e2 = 1 - 9 * s + 18 * s2 - 10 * s3
    e3 = -e0
    e4 = -24 * s + 84 * s2 - 60 * s3
    e5 = 3 * s - 12 * s2 + 10 * s3
    for j in range(f0.shape[1]):
        a0, a1, a2 = f0[i, j], f1[i, j] * h, f2[i, j] * h * h
        c0, c1, c2 = f0[i + 1, j], f1[i + 1, j] * h, f2[i + 1, j] * h * h
        out[0, j] = a0 * b0 + a1 * b1 + a2 * b2 + c0 * b3 + c1 * b4 + c2 * b5
        out[1, j] = (a0 * d0 + a1 * d1 + a2 * d2 + c0 * d3 + c1 * d4 + c2 * d5) / h
        out[2, j] = (a0 * e0 + a1 * e1 + a2 * e2 + c0 * e3 + c1 * e4 + c2 * e5) / (h * h)


@njit(cache=True, error_model="numpy")
def work_arrays(n):
    """Scratch arrays of :func:`dlcc.control.closed_loop_step` for n generalized coordinates."""
    return (np.empty(n), np.empty(n), np.empty(n), np.empty((n, n)), np.empty(n), np.empty((2, n)),
            np.empty(4))


@njit(cache=True, error_model="numpy")
def _reference(t, t_nodes, f0, f1, f2, interp, t_ref):
    """Fill t_ref = [base x, y, ẋ, ẏ, ẍ, ÿ, θ_d, θ̇_d, θ̈_d] at time t."""
    hermite5(t, t_nodes, f0, f1, f2, interp)
    n_j = interp.shape[1] - 2
    for r in range(3):
        t_ref[2 * r] = interp[r, 0]
        t_ref[2 * r + 1] = interp[r, 1]
    for r in range(3):
        for j in range(n_j):
            t_ref[6 + r * n_j + j] = interp[r, 2 + j]


@njit(cache=True, error_model="numpy")
def reference_at(times, t_nodes, f0, f1, f2, rows):
    """Fill ``rows[i]`` with the reference [x, y, ẋ, ẏ, ẍ, ÿ, θ_d, θ̇_d, θ̈_d] at ``times[i]`` (one segment's samples).

    The quintic Hermite interpolation of the integrator (:func:`hermite5`), for callers that need the
    reference at many more instants than the output grid (the MuJoCo step loop).
    """
    interp = np.empty((3, f0.shape[1]))
    for i in range(times.shape[0]):
        _reference(times[i], t_nodes, f0, f1, f2, interp, rows[i])


@njit(cache=True, error_model="numpy", nogil=True)
def integrate(mode, y0, t_start, t_end, t_out, t_nodes, f0, f1, f2, rtol, atol, max_steps,
              law, scal, a, b, mff, kff, cff, tip, slope, nf,
              th_idx, fl_idx, payload, fl_all, tip_state_idx, tip_limit_m, y_out):
    """Integrate the closed loop from ``t_start`` to ``t_end`` with DOPRI5.

    Parameters
    ----------
    mode : int
        Torque source, see :data:`dlcc.control.MODES`.
    y0 : ndarray, shape (ny,)
        State at t_start: [q', q̇'] (twice that, nominal then plant, in mode 2).
    t_out : ndarray, shape (m,)
        Output times in (t_start, t_end], increasing.
    t_nodes, f0, f1, f2 : arrays
        Reference samples covering [t_start, t_end] (see :func:`hermite5`), columns
        [base x, base y, θ1..θN].
    rtol, atol : float
        Relative and absolute tolerance of the local error (scipy's RMS norm).
    max_steps : int
    tip_state_idx : ndarray of int
        Positions in y of each link's tip deflection.
    tip_limit_m : ndarray
        Divergence threshold of each tip deflection [m].
    y_out : ndarray, shape (m, ny)
        Output states at t_out.

    Returns
    -------
    status : int
        One of STATUS_*.
    n_filled : int
        Rows of y_out written.
    t_reached : float
    y_reached : ndarray, shape (ny,)
    n_rhs : int
    """
    n = 2 + th_idx.shape[0] + fl_all.shape[0]
    ny = y0.shape[0]
    n_j = th_idx.shape[0]
    q, qd, qdd, mass, bias, jac, ee = work_arrays(n)
    interp = np.empty((3, 2 + n_j))
    t_ref = np.empty(6 + 3 * n_j)
    k_st = np.empty((7, ny))
    y = y0.copy()
    t = t_start
    _reference(t, t_nodes, f0, f1, f2, interp, t_ref)
    f, _ = system_step(mode, t, t_ref, y, law, scal, a, b, mff, kff, cff,
                            tip, slope, nf, th_idx, fl_idx, payload, fl_all, q, qd, qdd, mass, bias,
                            jac, ee)
    n_rhs = 1
    span = t_end - t_start
    h = min(1e-4, span)
    h_min = 1e-14 * max(1.0, abs(t_end))
    i_out = 0
    m_out = t_out.shape[0]
    y_new = np.empty(ny)
    y_tmp = np.empty(ny)
    steps = 0
    err_old = 1e-4  # previous accepted error norm (PI step control)
    rejected_last = False
    while t < t_end:
        if steps >= max_steps:
            return STATUS_TOO_MANY_STEPS, i_out, t, y, n_rhs
        if h < h_min:
            return STATUS_STEP_TOO_SMALL, i_out, t, y, n_rhs
        if t + h > t_end:
            h = t_end - t
        k_st[0] = f
        for s in range(1, 6):
            for c in range(ny):
                acc = 0.0
                for r in range(s):
                    acc += _A[s, r] * k_st[r, c]
                y_tmp[c] = y[c] + h * acc
            _reference(t + _C[s] * h, t_nodes, f0, f1, f2, interp, t_ref)
            k_st[s], _ = system_step(mode, t + _C[s] * h, t_ref, y_tmp, law, scal, a, b,
                                          mff, kff, cff, tip, slope, nf, th_idx, fl_idx, payload,
                                          fl_all, q, qd, qdd, mass, bias, jac, ee)
        for c in range(ny):
            acc = 0.0
            for r in range(6):
                acc += _B[r] * k_st[r, c]
            y_new[c] = y[c] + h * acc
        t_new = t + h if t + h < t_end else t_end
        _reference(t_new, t_nodes, f0, f1, f2, interp, t_ref)
        f_new, _ = system_step(mode, t_new, t_ref, y_new, law, scal, a, b, mff,
                                    kff, cff, tip, slope, nf, th_idx, fl_idx, payload, fl_all, q, qd,
                                    qdd, mass, bias, jac, ee)
        k_st[6] = f_new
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
            f = f_new
            steps += 1
            for li in range(tip_state_idx.shape[0]):
                if abs(y[tip_state_idx[li]]) > tip_limit_m[li]:
                    return STATUS_DIVERGED, i_out, t, y, n_rhs
            # PI step control (Hairer-Wanner's DOPRI5, beta = 0.04): smooth at the stability boundary
            factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** -0.17 * err_old ** 0.04)
            if rejected_last:
                factor = min(factor, 1.0)
            rejected_last = False
            err_old = max(err, 1e-4)
            h *= max(0.2, factor)
        else:
            h *= max(0.2, 0.9 * err ** -0.2) if np.isfinite(err) else 0.2
            rejected_last = True
    return STATUS_DONE, i_out, t, y, n_rhs


@njit(cache=True, error_model="numpy", nogil=True)
def closed_loop_outputs(mode, times, states, t_ref_rows, law, scal, a, b, mff, kff,
                        cff, tip, slope, nf, th_idx, fl_idx, payload, fl_all, base_mass,
                        q_out, qd_out, qdd_out, tau_out, tip_out, force_out):
    """τ, q, q̇, q̈, tip position and base force at each output sample."""
    q, qd, qdd, mass, bias, jac, ee = work_arrays(q_out.shape[1])
    n = q_out.shape[1]
    for i in range(states.shape[0]):
        _, tau = system_step(mode, times[i], t_ref_rows[i], states[i], law, scal, a,
                                  b, mff, kff, cff, tip, slope, nf, th_idx, fl_idx, payload, fl_all,
                                  q, qd, qdd, mass, bias, jac, ee)
        q_out[i] = q
        qd_out[i] = qd
        qdd_out[i] = qdd
        tau_out[i] = tau
        tip_out[i, 0] = ee[0]
        tip_out[i, 1] = ee[1]
        for r in range(2):
            acc = bias[r] + base_mass * t_ref_rows[i, 4 + r]
            for c in range(n):
                acc += mass[r, c] * qdd[c]
            force_out[i, r] = acc
