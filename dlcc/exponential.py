"""Compiled exponential Rosenbrock integration (exprb43) with a frozen linear part: the paper's law's method.

The explicit Runge–Kutta pairs of :mod:`dlcc.integrator` step at hω ≈ 1.4–2.3 of the model's top mode, which
rings undamped (docs/speed.md). An exponential integrator integrates a linear part L of the right-hand side
exactly, so the ringing of the modes L holds no longer sets its step:

    y' = f(t, y) = L y + N(t, y),  y(t + τ) = y + τ φ₁(τL) f + τ² φ₂(τL) w + ∫₀^τ e^{(τ−σ)L} g(σ) dσ,

with φ_k the φ-functions (φ₀(z) = e^z, φ_{k+1}(z) = (φ_k(z) − 1/k!)/z), w = J f + ∂f/∂t − L f the first
derivative of N along the solution (one directional difference, so the remainder g = N(t + σ) − N(t) − σ w is
O(σ²) whatever L is) and the remainder interpolated by a cubic in σ through two stages. That is exprb43 of
Hochbruck, Ostermann & Schweitzer (SIAM J. Numer. Anal. 47 (2009) 786; order 4, embedded order 3) when L = J; with
L frozen it is of order 3, since the stages' own O(h³) errors enter D₂ and D₃ through J − L, which the error
estimate below does not see, so its accuracy at a tolerance is measured (docs/speed.md), not implied:

    U₂ = y + ½h φ₁(½hL) f + ¼h² φ₂(½hL) w,              D₂ = f(t + ½h, U₂) − f − L (U₂ − y) − ½h w,
    U₃ = y + h φ₁(hL) (f + D₂) + h² φ₂(hL) w,            D₃ = f(t + h, U₃) − f − L (U₃ − y) − h w,
    y₊ = y + h φ₁ f + h² φ₂ w + h φ₃ (16 D₂ − 2 D₃) + h φ₄ (12 D₃ − 48 D₂),

the φ_k at hL; the φ₄ term is the error estimate (the order-3 solution lacks it). An output time t + θh inside
a step is the same quadrature to θh (θh for h in every term, the cubic's coefficients kept). L is the
forward-difference Jacobian J of f, recomputed every :data:`LINEAR_REFRESH_S`; between refreshes it is frozen,
and the φ-functions act through its eigenbasis, L = V Λ V⁻¹: each step transforms f, w, D₂ and D₃ into it and
U₂, U₃, y₊ and the outputs out of it, m complex exponentials and an (n × m) complex matrix-vector product each,
where m ≤ n counts one eigenvalue of each conjugate pair of the real L (:func:`half_basis`: 8 of 12 at one element
per link, 12 of 20 on the reduced 4-element models). The eigenbasis comes from LAPACK's real decomposition
(``dgeev``, :mod:`dlcc.lapack`), whose pairs are exactly conjugate.

Measured (``python benchmarks/exponential.py --compiled``, docs/speed.md): at rtol 1e-5 it is about as accurate as
DOP853 at 1e-6, with 4.5–17 times fewer evaluations on the reduced 4-element models and 2.8–8.5 times fewer at one
element per link (1.7–3.1 and 1.2–2.3 times less time, before the half basis and the real decomposition, which
save another 4–16 % and 8–29 %). So
``[simulation] method = "auto"`` runs the paper's law with it, at its own default tolerances (rtol 1e-5, atol 1e-7:
``dlcc.simulation.DEFAULT_RTOL``, from the tolerance study of ``benchmarks/bench.py --convergence``), on a model
whose fastest link mode is at least ``dlcc.simulation.EXPONENTIAL_FROM_HZ`` (below, DOP853's long steps cost less
than its refreshes), the joint PD's on models whose fastest link mode is at least 1000 Hz (with a directional
difference of its own, below; :mod:`dlcc.controllers.joint_pd`) and the finite-element feed-forward's on every model
(:mod:`dlcc.controllers.fe_feedforward_pd`). Its eigenbasis must be well conditioned: a run
whose L has ‖V‖∞ ‖V⁻¹‖∞ above :data:`MAX_EIGENBASIS_CONDITION` returns status ``STATUS_ILL_CONDITIONED``, which
:func:`dlcc.simulation.simulate` runs again with DOP853 under ``"auto"`` and raises as
:class:`dlcc.errors.IntegrationError` when the case names this method. On the rigid feed-forward's open loop it is
less accurate and slower than DOP853, which that source keeps (:func:`dlcc.simulation.integration_method`).

Same calling convention, carry and statuses as :func:`dlcc.integrator.dop853`. The carry holds L and the time it
was computed, and a resumed call recomputes L's eigenbasis from it, so a paused run takes the same steps and
evaluations, to the bit, as one integrated at once.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from dlcc.integrator import (
    CARRY_LINEAR,
    CARRY_PAUSE_AT,
    CARRY_STARTED,
    CARRY_T_LINEAR,
    H_MIN_PER_S,
    STATUS_DIVERGED,
    STATUS_DONE,
    STATUS_ILL_CONDITIONED,
    beyond_small_deflection,
    pause_carry,
    resume_carry,
    step_guard,
    step_scratch,
    window_growth,
)
from dlcc.interpolation import reference_row
from dlcc.lapack import real_eigenvectors
from dlcc.rate_kinds import ByRateKind, stage_rate

#: The linear part is recomputed at the first step that starts this long [s] after it was last computed. 20 ms
#: was the better of 20 and 100 ms, or within 3 % of it, on four of the six models of the benchmark (case 2 prefers
#: 100 ms; docs/speed.md).
LINEAR_REFRESH_S = 0.02

#: Largest ‖V‖∞ ‖V⁻¹‖∞ of the linear part's eigenbasis a run integrates with (the shipped cases: 5e3–3e5); above,
#: the run raises :class:`dlcc.errors.IntegrationError`.
MAX_EIGENBASIS_CONDITION = 1e10

#: Directional-difference increment [s] of w (along the solution, ε f in the state) where a controller module sets
#: none: the paper's law's. A run takes its controller's (``StepControl.direction_step_s``), at most half the
#: segment. The quotient's rounding error falls as 1/ε and its truncation error (the curvature of f along (1, f))
#: grows as ε, and the error estimate sees neither: at 1e-7 s rounding bound the steps under the joint PD near its
#: capacity (1.9 million evaluations on case 2's reduced model at 16 kg, 23 thousand at 1e-4 s, as accurate), while
#: under the paper's law 1e-4 s moved the evaluations by −26 % to +0.2 % at the default tolerance but doubled them at
#: rtol 1e-9 (docs/speed.md, "The PD controllers on fine meshes").
DIRECTION_STEP_S = 1e-7

_INVERSE_FACTORIAL_17 = 1.0 / 355687428096000.0  # 1/17!, the 14th term of φ₄'s series


@njit(cache=True, error_model="numpy", inline="always")
def phi_values(z, out):
    """φ₁..φ₄(z) into ``out[0:4]`` (complex z): Taylor below |z| = 0.5 (φ₄'s series, then up by
    φ_k = z φ_{k+1} + 1/k!), else down from e^z by φ_{k+1} = (φ_k − 1/k!)/z."""
    if abs(z) < 0.5:  # 14 terms: the next is below 0.5^14 / 18! = 1e-20
        acc = 0.0 + 0.0j
        inv = _INVERSE_FACTORIAL_17
        for j in range(13, -1, -1):
            acc = acc * z + inv
            inv *= j + 4  # 1/(j + 3)!, the next, lower term's
        out[3] = acc
        out[2] = z * out[3] + 1.0 / 6.0
        out[1] = z * out[2] + 0.5
        out[0] = z * out[1] + 1.0
    else:
        e = np.exp(z)
        out[0] = (e - 1.0) / z
        out[1] = (out[0] - 1.0) / z
        out[2] = (out[1] - 0.5) / z
        out[3] = (out[2] - 1.0 / 6.0) / z


@njit(cache=True, error_model="numpy", inline="always")
def _to_modes(vinv, x, out):
    """out = V⁻¹ x (x real, out complex; ``vinv`` of shape (m, n), m ≤ n: the rows of :func:`half_basis`)."""
    for i in range(vinv.shape[0]):
        acc = 0.0 + 0.0j
        for j in range(x.shape[0]):
            acc += vinv[i, j] * x[j]
        out[i] = acc


@njit(cache=True, error_model="numpy", inline="always")
def _from_modes(vec, c, base, out):
    """out = base + Re(V c) (``vec`` of shape (n, m), m ≤ n: the columns of :func:`half_basis`)."""
    for i in range(base.shape[0]):
        acc = 0.0
        for j in range(vec.shape[1]):
            acc += vec[i, j].real * c[j].real - vec[i, j].imag * c[j].imag
        out[i] = base[i] + acc


@njit(cache=True, error_model="numpy", inline="always")
def phi_rows(s, lam, out):
    """φ₁..φ₄(s λ_i) of every eigenvalue into ``out[i, 0:4]`` (shape (m, 4), complex; m eigenvalues)."""
    for i in range(lam.shape[0]):
        phi_values(s * lam[i], out[i])


@njit(cache=True, error_model="numpy", inline="always")
def quadrature_output(theta, h, phis, cf, cw, a3, a4, vec, y, acc, out):
    """The state at t + θh from a step's quadrature into ``out`` (θ = 1: the step's result):

    out = y + Re V [θh φ₁(θhΛ) cf + (θh)² φ₂(θhΛ) cw + θ³ φ₃(θhΛ) a3 + θ⁴ φ₄(θhΛ) a4],

    with ``phis`` the φ-functions at θhΛ (:func:`phi_rows`, shape (m, 4)), the modal (V⁻¹) coefficients cf of f,
    cw of w, and a3, a4 of h (16 D₂ − 2 D₃) and h (12 D₃ − 48 D₂): the variation-of-constants integral to θh with
    the remainder g(s) = a s² + b s³ (a3 = 2h a, a4 = 6h b). The modal arrays cf, cw, a3, a4 and the complex
    scratch ``acc`` have shape (m,), ``vec`` (n, m) (the full basis, m = n, or :func:`half_basis`), y and ``out``
    (n,)."""
    th_h = theta * h
    for i in range(phis.shape[0]):
        acc[i] = (phis[i, 0] * th_h * cf[i] + phis[i, 1] * (th_h * th_h) * cw[i] + phis[i, 2] * theta ** 3 * a3[i]
                  + phis[i, 3] * theta ** 4 * a4[i])
    _from_modes(vec, acc, y, out)


@njit(cache=True, error_model="numpy", inline="always")
def _remainder(f_stage, f0, lin, u, y, w, s, out):
    """out = f_stage − f0 − L (u − y) − s w: the nonlinear remainder g at a stage."""
    n = y.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += lin[i, j] * (u[j] - y[j])
        out[i] = f_stage[i] - f0[i] - acc - s * w[i]


def _forward_jacobian(mode, t, y, f0, segment, law, arm, payload, work, interp, t_ref, y_tmp, df, lin):
    """The forward-difference Jacobian of f at (t, y), f(t, y) = ``f0``, into ``lin`` (ny evaluations; increment
    1e-7 max(1, |y_k|), as :func:`dlcc.rate_kinds.flexural_jacobian`)."""
    n = y.shape[0]
    reference_row(t, segment, interp, t_ref)
    for k in range(n):
        d = 1e-7 * max(1.0, abs(y[k]))
        y_tmp[:] = y
        y_tmp[k] += d
        stage_rate(mode, t, t_ref, y_tmp, law, arm, payload, work, df)
        for i in range(n):
            lin[i, k] = (df[i] - f0[i]) / d


#: :func:`_forward_jacobian` compiled for each right-hand side kind, called from :func:`_integrate_exprb43`'s kernel
#: of the same kind (:class:`dlcc.rate_kinds.ByRateKind`).
_jacobian_into = ByRateKind(_forward_jacobian, law_arg=5)


@njit(cache=True, error_model="numpy")
def _eigenbasis(lin):
    """L = V Λ V⁻¹ in its half form (:func:`half_basis`): (Λ_h, V_h, V_h⁻¹, ‖V‖∞ ‖V⁻¹‖∞), from LAPACK's real
    decomposition (:func:`dlcc.lapack.real_eigenvectors`) and the real inverse of its basis."""
    wr, wi, basis = real_eigenvectors(lin)
    return half_basis(wr, wi, basis, np.linalg.inv(basis))


@njit(cache=True, error_model="numpy")
def half_basis(wr, wi, basis, rows):
    """The eigenbasis of a real L with one eigenvalue of each complex-conjugate pair, and its condition number.

    LAPACK's real decomposition (``dgeev``, :func:`dlcc.lapack.real_eigenvectors`) gives a pair's eigenvectors as
    a ± i b from two real columns a, b of a real basis R, L R = R Λ_R with Λ_R block-diagonal. The rows of V⁻¹ for
    that pair are then ½ (r_a ∓ i r_b), with r_a, r_b the two rows of R⁻¹, exactly conjugate as the columns are.
    For real x the pair's two terms in V φ(hΛ) V⁻¹ x are conjugates, so their sum is Re((a + i b) φ(hλ) (r_a − i
    r_b) x): each pair is kept once, as the column a + i b and the row r_a − i r_b, and each real eigenvalue as
    its column and row of R and R⁻¹. A step's modal operations then run over m of the n eigenvalues (8 of 12 on
    the shipped cases at one element per link, whose four joint eigenvalues are real; 12 of 20 on the reduced
    4-element models), and Re(V_h φ(hΛ_h) V_h⁻¹) is V φ(hΛ) V⁻¹ to rounding whatever the pairs are: a repeated
    or near-defective real eigenvalue that LAPACK returns as a pair ± a tiny imaginary part has exactly conjugate
    halves too, so no pair is ever matched by its values.

    Parameters
    ----------
    wr, wi : ndarray, shape (n,)
        Real and imaginary parts of the eigenvalues, each pair consecutive with wi > 0 first (LAPACK's order).
    basis : ndarray, shape (n, n)
        R: the real eigenvector of each real eigenvalue, a and b of each pair.
    rows : ndarray, shape (n, n)
        R⁻¹.

    Returns
    -------
    lam : ndarray, shape (m,), complex
        Λ_h: the real eigenvalues and the pairs' members of positive imaginary part.
    vec : ndarray, shape (n, m), complex
        V_h, so that an (n,) state is Re(V_h c) of its (m,) modal coefficients c.
    vinv : ndarray, shape (m, n), complex
        V_h⁻¹ in the sense c = V_h⁻¹ x.
    cond : float
        ‖V‖∞ ‖V⁻¹‖∞ of the full complex basis V (unit-norm eigenvectors), against
        :data:`MAX_EIGENBASIS_CONDITION`.
    """
    n = wr.shape[0]
    m = 0
    j = 0
    while j < n:
        j += 2 if wi[j] > 0.0 else 1
        m += 1
    lam = np.empty(m, np.complex128)
    vec = np.empty((n, m), np.complex128)
    vinv = np.empty((m, n), np.complex128)
    norm_v = np.zeros(n)  # the full basis's absolute row sums, a pair's column counted twice
    norm_vinv = 0.0
    k = 0
    j = 0
    while j < n:
        if wi[j] > 0.0:
            lam[k] = complex(wr[j], wi[j])
            row_sum = 0.0
            for r in range(n):
                vec[r, k] = complex(basis[r, j], basis[r, j + 1])
                vinv[k, r] = complex(rows[j, r], -rows[j + 1, r])
                norm_v[r] += 2.0 * abs(vec[r, k])
                row_sum += 0.5 * abs(vinv[k, r])
            j += 2
        else:
            lam[k] = complex(wr[j], 0.0)
            row_sum = 0.0
            for r in range(n):
                vec[r, k] = basis[r, j]
                vinv[k, r] = rows[j, r]
                norm_v[r] += abs(basis[r, j])
                row_sum += abs(rows[j, r])
            j += 1
        norm_vinv = max(norm_vinv, row_sum)
        k += 1
    return lam, vec, vinv, norm_v.max() * norm_vinv


@njit(cache=True, error_model="numpy")
def _modal_scratch(m):
    """Complex scratch of a step in an eigenbasis of m eigenvalues: cf, cw, c2, c3, acc (m,), φ at h and at an
    output time (m, 4)."""
    return (np.empty(m, np.complex128), np.empty(m, np.complex128), np.empty(m, np.complex128),
            np.empty(m, np.complex128), np.empty(m, np.complex128), np.empty((m, 4), np.complex128),
            np.empty((m, 4), np.complex128))


def _integrate_exprb43(mode, y0, segment, t_end, t_out, options, law, arm, y_out, carry):
    """Integrate the arm as :func:`dlcc.integrator.dop853` does, with exprb43 and a frozen linear part.

    Per step: the directional difference for w, two stages and the rate at the step's end (4 evaluations; a step
    whose state or end rate is not finite fails, as in DOP853); per refresh of L, one more per state. The step
    grows by 0.9 e^(−1/4) within [0.2, 5], e the largest error norm of the last three accepted steps (DOP853's
    window), not right after a rejection; a rejected step shrinks by 0.9 err^(−1/4), at least 0.2. The error norm
    is scipy's RMS norm of the φ₄ term. Parameters and returns: :func:`dlcc.integrator.dopri5`; besides its
    statuses, ``STATUS_ILL_CONDITIONED`` (module docstring).
    """
    rtol, atol, max_steps = options.rtol, options.atol, options.max_steps
    tip_state_idx, tip_limit_m = options.tip_state_index, options.tip_limit_m
    ny = y0.shape[0]
    work, interp, t_ref, y_new, y_tmp = step_scratch(arm, ny)
    payload = arm.payload  # every evaluation: stage_rate of this kernel's kind (dlcc.rate_kinds.ByRateKind)
    lin = np.empty((ny, ny))
    f0, f_stage, w, d2, d3, u = (np.empty(ny), np.empty(ny), np.empty(ny), np.empty(ny), np.empty(ny),
                                 np.empty(ny))
    phi_half = np.empty(4, np.complex128)
    zeros = np.zeros(ny)
    y = y0.copy()
    h_min = H_MIN_PER_S * max(1.0, abs(t_end))
    pause_at = carry.values[CARRY_PAUSE_AT]
    n_rhs = 0
    v = carry.values
    if v[CARRY_STARTED] == 0.0:
        t = segment.t_start_s
        reference_row(t, segment, interp, t_ref)
        stage_rate(mode, t, t_ref, y, law, arm, payload, work, f0)
        n_rhs += 1
        h = min(1e-4, t_end - t)
        i_out, steps, err_old, err_older, rejected_last = 0, 0, 0.0, 0.0, False
        t_lin = t
        _jacobian_into(mode, t, y, f0, segment, law, arm, payload, work, interp, t_ref, y_tmp, f_stage, lin)
        n_rhs += ny
    else:  # where the call before stopped, with the same L (its eigenbasis recomputed from it, to the bit)
        t, h, i_out, steps, err_old, err_older, rejected_last = resume_carry(carry, f0)
        t_lin = v[CARRY_T_LINEAR]
        for i in range(ny):
            for j in range(ny):
                lin[i, j] = v[CARRY_LINEAR + i * ny + j]
    lam, vec, vinv, cond = _eigenbasis(lin)
    cf, cw, c2, c3, acc, phi_h, phi_out = _modal_scratch(lam.shape[0])
    while t < t_end:
        stop = step_guard(steps, max_steps, h, h_min)
        if stop >= 0:
            return stop, i_out, t, y, n_rhs
        if t - t_lin >= LINEAR_REFRESH_S:
            t_lin = t
            _jacobian_into(mode, t, y, f0, segment, law, arm, payload, work, interp, t_ref, y_tmp, f_stage,
                           lin)
            n_rhs += ny
            lam, vec, vinv, cond = _eigenbasis(lin)
            if lam.shape[0] != cf.shape[0]:
                cf, cw, c2, c3, acc, phi_h, phi_out = _modal_scratch(lam.shape[0])
        if not cond <= MAX_EIGENBASIS_CONDITION:
            return STATUS_ILL_CONDITIONED, i_out, t, y, n_rhs
        # w = J f + ∂f/∂t − L f along the solution, backwards at the segment's end (ε ≤ half the segment, so one
        # of the two stays inside it)
        eps = min(options.direction_step_s, 0.5 * (t_end - segment.t_start_s))
        if t + eps > t_end:
            eps = -eps
        for i in range(ny):
            y_tmp[i] = y[i] + eps * f0[i]
        reference_row(t + eps, segment, interp, t_ref)
        stage_rate(mode, t + eps, t_ref, y_tmp, law, arm, payload, work, f_stage)
        n_rhs += 1
        for i in range(ny):
            acc_l = 0.0
            for j in range(ny):
                acc_l += lin[i, j] * f0[j]
            w[i] = (f_stage[i] - f0[i]) / eps - acc_l
        _to_modes(vinv, f0, cf)
        _to_modes(vinv, w, cw)
        while True:
            if t + h > t_end:
                h = t_end - t
            for i in range(lam.shape[0]):
                phi_values(0.5 * h * lam[i], phi_half)
                acc[i] = phi_half[0] * (0.5 * h) * cf[i] + phi_half[1] * (0.25 * h * h) * cw[i]
                phi_values(h * lam[i], phi_h[i])
            _from_modes(vec, acc, y, u)
            reference_row(t + 0.5 * h, segment, interp, t_ref)
            stage_rate(mode, t + 0.5 * h, t_ref, u, law, arm, payload, work, f_stage)
            _remainder(f_stage, f0, lin, u, y, w, 0.5 * h, d2)
            _to_modes(vinv, d2, c2)
            for i in range(lam.shape[0]):
                acc[i] = phi_h[i, 0] * h * (cf[i] + c2[i]) + phi_h[i, 1] * (h * h) * cw[i]
            _from_modes(vec, acc, y, u)
            t_new = t + h if t + h < t_end else t_end
            reference_row(t_new, segment, interp, t_ref)
            stage_rate(mode, t_new, t_ref, u, law, arm, payload, work, f_stage)
            _remainder(f_stage, f0, lin, u, y, w, h, d3)
            _to_modes(vinv, d3, c3)
            n_rhs += 2
            # c2, c3 become the cubic's coefficients 16 D₂ − 2 D₃ and 12 D₃ − 48 D₂, times h
            for i in range(lam.shape[0]):
                a3 = h * (16.0 * c2[i] - 2.0 * c3[i])
                a4 = h * (12.0 * c3[i] - 48.0 * c2[i])
                c2[i], c3[i] = a3, a4
                acc[i] = phi_h[i, 3] * a4
            _from_modes(vec, acc, zeros, d3)  # the error estimate, into d3
            quadrature_output(1.0, h, phi_h, cf, cw, c2, c3, vec, y, acc, y_new)
            err = 0.0
            finite = True
            for i in range(ny):
                sc = atol + rtol * max(abs(y[i]), abs(y_new[i]))
                err += (d3[i] / sc) ** 2
                if not np.isfinite(y_new[i]):
                    finite = False
            err = np.sqrt(err / ny) if finite else np.inf
            if err <= 1.0:  # the rate at the step's end, the next step's f: a non-finite one fails the step
                reference_row(t_new, segment, interp, t_ref)
                stage_rate(mode, t_new, t_ref, y_new, law, arm, payload, work, f_stage)
                n_rhs += 1
                for i in range(ny):
                    if not np.isfinite(f_stage[i]):
                        err = np.inf
                if err <= 1.0:
                    break
            h *= max(0.2, 0.9 * err ** -0.25) if np.isfinite(err) else 0.2
            rejected_last = True
            stop = step_guard(steps, max_steps, h, h_min)
            if stop >= 0:
                return stop, i_out, t, y, n_rhs
        while i_out < t_out.shape[0] and t_out[i_out] <= t_new:
            theta = (t_out[i_out] - t) / h
            if t_out[i_out] == t_new:
                y_out[i_out, :] = y_new
            else:
                phi_rows(theta * h, lam, phi_out)
                quadrature_output(theta, h, phi_out, cf, cw, c2, c3, vec, y, acc, y_out[i_out])
            i_out += 1
        t = t_new
        y[:] = y_new
        f0[:] = f_stage
        steps += 1
        if beyond_small_deflection(y, tip_state_idx, tip_limit_m):
            return STATUS_DIVERGED, i_out, t, y, n_rhs
        h *= window_growth(err, err_old, err_older, rejected_last, 0.25, 5.0)
        err_older, err_old = err_old, err
        rejected_last = False
        if i_out >= pause_at:
            break
    pause_carry(carry, t, h, i_out, steps, err_old, err_older, rejected_last, f0)
    v[CARRY_T_LINEAR] = t_lin
    for i in range(ny):
        for j in range(ny):
            v[CARRY_LINEAR + i * ny + j] = lin[i, j]
    return STATUS_DONE, i_out, t, y, n_rhs


#: :func:`_integrate_exprb43` compiled for each right-hand side kind (:class:`dlcc.rate_kinds.ByRateKind`).
exprb43 = ByRateKind(_integrate_exprb43, law_arg=6)
