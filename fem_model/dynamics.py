"""Mass matrix, velocity terms and end-effector kinematics (paper eqs. 1–2).

The model is the floating-frame finite-element model of the paper's reference
[9]: each link has a body frame at its joint rotating with angle φi, and a
material point at abscissa x of link i sits at

    r(x) = O_i + R(φ_i) [x, v_i(x)]ᵀ,      v_i(x) = N(x) δ_i,

with small (linear) transverse deflection and no axial shortening. The
equations of motion follow from Lagrange's equations written in Kane's form,
which is exactly equivalent for this kinetic energy:

    M(q) q̈ + h(q, q̇) + C q̇ + K q = Q,                    (eq. 1, f = -(h + C q̇ + K q))

with M = Σ ∫ ρA Jrᵀ Jr dx and h = Σ ∫ ρA Jrᵀ c_r dx, where ṙ = Jr q̇ and
c_r = r̈ − Jr q̈ (the velocity-product acceleration). The integrals over x are
the shape integrals of :class:`fem_model.beam.LinkIntegrals`; the kinematics
is propagated joint by joint. Point masses (hubs, payload) add m Jᵀ J and
m Jᵀ c; rotary inertias add I J_φᵀ J_φ (φ is linear in q, so c_φ = 0).

Everything that runs inside the ODE right-hand side is compiled with numba.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from fem_model.arm import ArmModel
from fem_model.errors import ModelError


@njit(cache=True, error_model="numpy", inline="always")
def dynamics_kernel_inline(q, qd, arm, payload, mass, bias, ee_jac, ee_out, frame):
    """Fill M, the bias b = h + C q̇ + K q, the end-effector Jacobian and position (inlined where it is called).

    :func:`dynamics_kernel` is the same kernel as a function of its own. This inlined form is for the
    closed loop's right-hand side (:func:`dlcc.control.linearized_rate`): a compiled function that calls
    another one with the model's structures keeps the reference counting of every array in them (numba
    cannot prove the callee leaves them alone), about 90 atomic operations per right-hand side, 40 % of
    its time (counted with gdb, docs/speed.md); in a function that calls nothing numba's pruning removes
    most of them.

    Parameters
    ----------
    q, qd : ndarray, shape (n,)
        Generalized coordinates and rates.
    arm : ArmArrays
        The model (:attr:`fem_model.arm.ArmModel.arrays`).
    payload : ndarray, shape (2,)
        Payload mass and rotary inertia to use (``arm.payload`` for the plant; a controller's model
        may assume another).
    mass : ndarray, shape (n, n)
        Output M(q) (overwritten).
    bias : ndarray, shape (n,)
        Output h(q, q̇) + C q̇ + K q (overwritten).
    ee_jac : ndarray, shape (2, n)
        Output end-effector Jacobian J, so that Ṗ = J q̇ (eq. 2).
    ee_out : ndarray, shape (4,)
        Output [Px, Py, cx, cy]: tip position [m] and P̈ − J q̈ [m/s²].
    frame : ndarray, shape (3, n)
        Scratch (overwritten): ∂φ/∂q and the link frame's Jacobian rows, kept outside so that the
        right-hand side allocates nothing (an allocation costs about 80 ns here, a third of the kernel).
    """
    scal, a, b, tip, slope = arm.link_scalars, arm.shape_a, arm.shape_b, arm.tip_shape, arm.slope_shape
    mff, kff, cff = arm.mass_ff, arm.stiffness_ff, arm.damping_ff
    nf, th_idx, fl_idx = arm.n_flex, arm.theta_index, arm.flex_start
    n = q.shape[0]
    n_links = scal.shape[0]
    mass[:, :] = 0.0
    bias[:] = 0.0
    jo = ee_jac
    jo[:, :] = 0.0
    jo[0, 0] = 1.0
    jo[1, 1] = 1.0
    co0 = 0.0
    co1 = 0.0
    ox = q[0]
    oy = q[1]
    jphi, a0, a1 = frame[0], frame[1], frame[2]
    jphi[:] = 0.0
    a0[:] = 0.0
    a1[:] = 0.0
    phi = 0.0
    for i in range(n_links):
        ti = th_idx[i]
        fi = fl_idx[i]
        k = nf[i]
        # q = [x0, y0, θ1, δ1, θ2, δ2, ...]: until link i adds its own flexure, its frame moves with the coordinates
        # up to θ_i only, so jo, jphi, a0 and a1 are zero beyond na and the loops below skip those zeros
        na = ti + 1
        phi += q[ti]
        jphi[ti] += 1.0
        phid = 0.0
        for c in range(na):
            phid += jphi[c] * qd[c]
        length = scal[i, 0]
        m = scal[i, 1]
        s1 = scal[i, 2]
        jr = scal[i, 3]
        hub_m = scal[i, 4]
        hub_i = scal[i, 5]
        # hub at joint i: point mass at O_i; rotary inertia turning with φ_i
        if hub_m != 0.0 or hub_i != 0.0:
            for r in range(na):
                for c in range(na):
                    mass[r, c] += hub_m * (jo[0, r] * jo[0, c] + jo[1, r] * jo[1, c]) \
                        + hub_i * jphi[r] * jphi[c]
                bias[r] += hub_m * (jo[0, r] * co0 + jo[1, r] * co1)
        cs = np.cos(phi)
        sn = np.sin(phi)
        # Jacobian and bias acceleration of O_i in the link frame (Rᵀ J_O, Rᵀ c_O)
        for c in range(na):
            a0[c] = cs * jo[0, c] + sn * jo[1, c]
            a1[c] = -sn * jo[0, c] + cs * jo[1, c]
        ct0 = cs * co0 + sn * co1
        ct1 = -sn * co0 + cs * co1
        ad = 0.0
        add = 0.0
        dmd = 0.0
        dmdd = 0.0
        vl = 0.0
        vld = 0.0
        sl = 0.0
        for j in range(k):
            dj = q[fi + j]
            ddj = qd[fi + j]
            ad += a[i, j] * dj
            add += a[i, j] * ddj
            vl += tip[i, j] * dj
            vld += tip[i, j] * ddj
            sl += slope[i, j] * dj
            for jj in range(k):
                dmd += dj * mff[i, j, jj] * q[fi + jj]
                dmdd += dj * mff[i, j, jj] * qd[fi + jj]
        # ∫ρA S p dx = [-a·δ, S1]; ∫ρA |p|² dx = J + δᵀ Mff δ
        sv0 = -ad
        sv1 = s1
        rot = jr + dmd
        for r in range(na):
            for c in range(na):
                mass[r, c] += m * (a0[r] * a0[c] + a1[r] * a1[c]) \
                    + (a0[r] * sv0 + a1[r] * sv1) * jphi[c] \
                    + jphi[r] * (sv0 * a0[c] + sv1 * a1[c]) \
                    + rot * jphi[r] * jphi[c]
        for j in range(k):
            cj = fi + j
            for r in range(na):
                val = a1[r] * a[i, j] + jphi[r] * b[i, j]
                mass[r, cj] += val
                mass[cj, r] += val
            for jj in range(k):
                mass[cj, fi + jj] += mff[i, j, jj]
        # velocity terms: ∫ρA Jlᵀ c_l dx with c_l = c̃ − φ̇² p + 2 φ̇ S ṗ
        g0 = m * ct0 - phid * phid * s1 - 2.0 * phid * add
        g1 = m * ct1 - phid * phid * ad
        gphi = sv0 * ct0 + sv1 * ct1 + 2.0 * phid * dmdd
        for r in range(na):
            bias[r] += a0[r] * g0 + a1[r] * g1 + jphi[r] * gphi
        for j in range(k):
            mdj = 0.0
            el = 0.0
            for jj in range(k):
                mdj += mff[i, j, jj] * q[fi + jj]
                el += kff[i, j, jj] * q[fi + jj] + cff[i, j, jj] * qd[fi + jj]
            bias[fi + j] += a[i, j] * ct1 - phid * phid * mdj + el
        # propagate to the tip of link i = origin of joint i+1
        rsp0 = -cs * vl - sn * length  # R S p_L
        rsp1 = -sn * vl + cs * length
        for c in range(na):
            jo[0, c] += rsp0 * jphi[c]
            jo[1, c] += rsp1 * jphi[c]
        for j in range(k):
            jo[0, fi + j] += -sn * tip[i, j]
            jo[1, fi + j] += cs * tip[i, j]
        rp0 = cs * length - sn * vl  # R p_L
        rp1 = sn * length + cs * vl
        co0 += -phid * phid * rp0 - 2.0 * phid * cs * vld
        co1 += -phid * phid * rp1 - 2.0 * phid * sn * vld
        ox += rp0
        oy += rp1
        for j in range(k):
            jphi[fi + j] += slope[i, j]
        phi += sl
    mp = payload[0]
    ip = payload[1]
    if mp != 0.0 or ip != 0.0:
        for r in range(n):
            for c in range(n):
                mass[r, c] += mp * (jo[0, r] * jo[0, c] + jo[1, r] * jo[1, c]) + ip * jphi[r] * jphi[c]
            bias[r] += mp * (jo[0, r] * co0 + jo[1, r] * co1)
    ee_out[0] = ox
    ee_out[1] = oy
    ee_out[2] = co0
    ee_out[3] = co1


@njit(cache=True, error_model="numpy")
def dynamics_kernel(q, qd, arm, payload, mass, bias, ee_jac, ee_out, frame):
    """Fill M, the bias b = h + C q̇ + K q, the end-effector Jacobian and position (:func:`dynamics_kernel_inline`)."""
    dynamics_kernel_inline(q, qd, arm, payload, mass, bias, ee_jac, ee_out, frame)


def evaluate(
    model: ArmModel, q: np.ndarray, qd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Evaluate the model at one state.

    Parameters
    ----------
    model : ArmModel
    q, qd : ndarray, shape (n_q,)

    Returns
    -------
    mass : ndarray, shape (n_q, n_q)
        M(q), symmetric positive definite.
    bias : ndarray, shape (n_q,)
        h(q, q̇) + C q̇ + K q, so that M q̈ + bias = Q (the paper's f is −bias).
    ee_jacobian : ndarray, shape (2, n_q)
        J(q) with Ṗ = J q̇.
    ee : ndarray, shape (4,)
        [Px, Py] tip position [m] and [cx, cy] = P̈ − J q̈ [m/s²].
    """
    n = model.n_q
    q = np.ascontiguousarray(q, dtype=float)
    qd = np.ascontiguousarray(qd, dtype=float)
    if q.shape != (n,) or qd.shape != (n,):
        raise ModelError(f"q and qd must have shape ({n},), got {q.shape} and {qd.shape}")
    mass = np.empty((n, n))
    bias = np.empty(n)
    jac = np.empty((2, n))
    ee = np.empty(4)
    dynamics_kernel(q, qd, model.arrays, model.arrays.payload, mass, bias, jac, ee, np.empty((3, n)))
    return mass, bias, jac, ee


def mass_matrix(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """M(q), shape (n_q, n_q) (paper eq. 1)."""
    return evaluate(model, q, np.zeros(model.n_q))[0]


def kinetic_energy(model: ArmModel, q: np.ndarray, qd: np.ndarray) -> float:
    """½ q̇ᵀ M q̇ [J]."""
    mass = mass_matrix(model, q)
    return 0.5 * float(qd @ mass @ qd)


def strain_energy(model: ArmModel, q: np.ndarray) -> float:
    """½ qᵀ K q [J]."""
    return 0.5 * float(q @ model.stiffness_matrix() @ q)
