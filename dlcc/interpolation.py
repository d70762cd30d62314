"""Quintic Hermite interpolation: the reference between its samples, and DOP853's output times inside a step.

Both interpolate a function from its value and first two derivatives at the two ends of an interval
(:func:`_quintic_weights`): the reference from its samples of (f, ḟ, f̈) (:func:`hermite5`, read by every kernel
through :func:`reference_row`), a step's output times from the state and its rate at the step's two ends
(:func:`hermite_outputs`). Compiled with numba, inlined into the integrators (:mod:`dlcc.integrator`).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def sample_interval(t_nodes, t):
    """The sample interval of ``t``: the largest i ≤ k − 2 with t_nodes[i] < t (0 if none), as
    ``np.searchsorted(t_nodes, t) − 1`` clipped to [0, k − 2] gives it (a NaN ``t``: 0).

    Guessed from the nodes' mean spacing (the grid is uniform but for the segment's ends) and corrected by
    walking, a step or two: a binary search over thousands of samples cost 15 ns of every stage.
    """
    k = t_nodes.shape[0]
    x = (t - t_nodes[0]) / (t_nodes[k - 1] - t_nodes[0]) * (k - 1)
    i = 0
    if x >= k - 2:  # clamped as a float: the conversion of a huge or infinite one is undefined
        i = k - 2
    elif x > 0.0:
        i = int(x)
    while i > 0 and t_nodes[i] >= t:
        i -= 1
    while i < k - 2 and t_nodes[i + 1] < t:
        i += 1
    return i


@njit(cache=True, error_model="numpy", inline="always")
def _quintic_weights(s):
    """The quintic Hermite basis on [0, 1] at ``s``: the weights (b0 … b5) of f(0), f'(0), f''(0), f(1), f'(1),
    f''(1) (derivatives in s) in f(s), then their s-derivatives (d0 … d5), the weights in f'(s)."""
    s2 = s * s
    s3 = s2 * s
    s4 = s3 * s
    s5 = s4 * s
    d0 = -30 * s2 + 60 * s3 - 30 * s4
    return (1 - 10 * s3 + 15 * s4 - 6 * s5, s - 6 * s3 + 8 * s4 - 3 * s5, 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5,
            10 * s3 - 15 * s4 + 6 * s5, -4 * s3 + 7 * s4 - 3 * s5, 0.5 * s3 - s4 + 0.5 * s5,
            d0, 1 - 18 * s2 + 32 * s3 - 15 * s4, s - 4.5 * s2 + 6 * s3 - 2.5 * s4,
            -d0, -12 * s2 + 28 * s3 - 15 * s4, 1.5 * s2 - 4 * s3 + 2.5 * s4)


@njit(cache=True, error_model="numpy", inline="always")
def hermite_outputs(y, y_new, rate, rate_new, t, t_new, t_out, i_out, y_out, m):
    """Fill ``y_out`` at the output times from ``t_out[i_out]`` on inside the step (t, t_new], from its two ends.

    The state is made of blocks [q', q̇'] of m coordinates each (one block in modes 0 and 1, the nominal arm's
    and the plant's in mode 2), and every right-hand side returns q̇' as the rate of q' exactly. So each q' has
    its value, rate and acceleration (the second half of ``rate`` and ``rate_new``, the state's rate at t and
    t_new) at both ends: q' is their quintic Hermite polynomial, q̇' its derivative. Error O(h⁶) in q', O(h⁵)
    in q̇' (h = t_new − t). Returns the index of the first output time after t_new.
    """
    h = t_new - t
    while i_out < t_out.shape[0] and t_out[i_out] <= t_new:
        b0, b1, b2, b3, b4, b5, d0, d1, d2, d3, d4, d5 = _quintic_weights((t_out[i_out] - t) / h)
        for start in range(0, y.shape[0], 2 * m):
            for i in range(start, start + m):
                v = i + m
                a0, a1, a2 = y[i], h * y[v], h * h * rate[v]
                c0, c1, c2 = y_new[i], h * y_new[v], h * h * rate_new[v]
                y_out[i_out, i] = a0 * b0 + a1 * b1 + a2 * b2 + c0 * b3 + c1 * b4 + c2 * b5
                y_out[i_out, v] = (a0 * d0 + a1 * d1 + a2 * d2 + c0 * d3 + c1 * d4 + c2 * d5) / h
        i_out += 1
    return i_out


@njit(cache=True, error_model="numpy", inline="always")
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
    i = sample_interval(t_nodes, t)
    h = t_nodes[i + 1] - t_nodes[i]
    s = (t - t_nodes[i]) / h
    s2 = s * s
    s3 = s2 * s
    b0, b1, b2, b3, b4, b5, d0, d1, d2, d3, d4, d5 = _quintic_weights(s)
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


@njit(cache=True, error_model="numpy", inline="always")
def reference_row(t, segment, interp, t_ref):
    """Fill t_ref = [base x, y, ẋ, ẏ, ẍ, ÿ, θ_d, θ̇_d, θ̈_d] at time t from a :class:`dlcc.problem.ReferenceSegment`.

    The one layout of the reference that every kernel reads (``interp`` is scratch, shape (3, 2 + N)).
    """
    hermite5(t, segment.t_nodes_s, segment.value, segment.rate, segment.accel, interp)
    n_j = interp.shape[1] - 2
    for r in range(3):
        t_ref[2 * r] = interp[r, 0]
        t_ref[2 * r + 1] = interp[r, 1]
    for r in range(3):
        for j in range(n_j):
            t_ref[6 + r * n_j + j] = interp[r, 2 + j]


@njit(cache=True, error_model="numpy")
def reference_at(times, segment, rows):
    """Fill ``rows[i]`` with the reference row (:func:`reference_row`) at ``times[i]``, inside one segment.

    The quintic Hermite interpolation of the integrator (:func:`hermite5`), for callers that need the
    reference at many more instants than the output grid (the MuJoCo step loop).
    """
    interp = np.empty((3, segment.value.shape[1]))
    for i in range(times.shape[0]):
        reference_row(times[i], segment, interp, rows[i])
