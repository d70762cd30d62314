"""Partial feedback linearization of the joint angles (paper eqs. 4–10) and the closed loop.

With the base prescribed, the rows of eq. 1 for the unprescribed coordinates
q' = [θ, q_f] read (eq. 4)

    A q̈' = r + B τ,   A = M'_2,   r = −(h + C q̇ + K q)' − M'_1 ẍ_b.

Eq. 5–6 write q̈' = F + G τ with F = A⁻¹ r and G the joint columns of A⁻¹;
eq. 7 keeps the joint rows, θ̈ = F_θ + G_θ τ, and the control law (eq. 9)

    τ = G_θ⁻¹ (−F_θ + ν),   ν = θ̈_d − λ1 (θ̇ − θ̇_d) − λ2 (θ − θ_d)    (eq. 10)

makes θ̈ = ν. We evaluate eq. 9 without forming A⁻¹: by the Schur complement,
G_θ⁻¹ (ν − F_θ) = A_θθ ν + A_θf q̈_f − r_θ with q̈_f = A_ff⁻¹ (r_f − A_fθ ν),
which is algebraically identical and also yields the internal (flexural)
dynamics of eq. 12, q̈_f, in the same solve. When the controller's model is the
plant (same payload) this is the whole closed loop; when the controller
assumes another payload, its torque is applied to the plant, q̈' = A⁻¹ (r + B τ).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from dlcc.controllers.law import FE_FEEDFORWARD_PD, FEEDBACK_LINEARIZATION
from fem_model.dynamics import dynamics_kernel, dynamics_kernel_inline


class Work(NamedTuple):
    """Scratch arrays of one evaluation of the arm (the data of a model/data split), n coordinates.

    After :func:`closed_loop_rate` or :func:`system_rate` they hold the plant's q, q̇, q̈, M, bias,
    end-effector Jacobian, [Px, Py, cx, cy] and the joint torques (``tau[:N]``) at that instant.
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    mass: np.ndarray
    bias: np.ndarray
    jac: np.ndarray
    ee: np.ndarray
    #: scratch of the kernels, so that a right-hand side allocates only what it returns: the dynamics
    #: kernel's link frame (3, n), and a residual (n), a matrix block (n, n), a right-hand side (n) and the
    #: new input ν (n) of the solves (their leading parts)
    frame: np.ndarray
    resid: np.ndarray
    block: np.ndarray
    rhs: np.ndarray
    nu: np.ndarray
    #: joint torques τ of the last evaluation [N·m] (leading N entries)
    tau: np.ndarray


@njit(cache=True, error_model="numpy")
def make_work(n):
    """Fresh :class:`Work` for an arm of n generalized coordinates."""
    return Work(np.empty(n), np.empty(n), np.empty(n), np.empty((n, n)), np.empty(n), np.empty((2, n)), np.empty(4),
                np.empty((3, n)), np.empty(n), np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n))


@njit(cache=True, error_model="numpy", inline="always")
def spd_solve(a, b, n):
    """Solve a x = b for the leading n × n block of a small symmetric positive definite ``a`` by Cholesky, in place.

    That block of ``a`` is overwritten by its factor and ``b[:n]`` by x (without slices, which would bring
    reference counting into :func:`linearized_rate`). For the 2–20 unknowns here this is several
    times cheaper inside the compiled loop than a LAPACK call with its copies; M (and so every
    diagonal block of it) is positive definite, tested along the paths.
    """
    for j in range(n):
        d = a[j, j]
        for k in range(j):
            d -= a[j, k] * a[j, k]
        d = np.sqrt(d)
        a[j, j] = d
        for i in range(j + 1, n):
            v = a[i, j]
            for k in range(j):
                v -= a[i, k] * a[j, k]
            a[i, j] = v / d
    for i in range(n):  # forward: L y = b
        v = b[i]
        for k in range(i):
            v -= a[i, k] * b[k]
        b[i] = v / a[i, i]
    for i in range(n - 1, -1, -1):  # back: Lᵀ x = y
        v = b[i]
        for k in range(i + 1, n):
            v -= a[k, i] * b[k]
        b[i] = v / a[i, i]


@njit(cache=True, error_model="numpy", inline="always")  # inlined: see dynamics_kernel_inline
def feedback_linearization(mass, bias, base_acc_x, base_acc_y, nu, th_idx, fl_all, qdd, work, tau):
    """Torque of eq. 9 and the resulting accelerations q̈ (θ̈ = ν, q̈_f of eq. 12).

    Parameters
    ----------
    mass : ndarray, shape (n, n)
    bias : ndarray, shape (n,)
        h + C q̇ + K q.
    base_acc_x, base_acc_y : float
        Prescribed base acceleration [m/s²].
    nu : ndarray, shape (≥ N,)
        New input ν of eq. 10 [rad/s²] (leading N entries).
    th_idx : ndarray of int, shape (N,)
    fl_all : ndarray of int, shape (nf,)
    qdd : ndarray, shape (n,)
        Output accelerations; base entries set to the base acceleration.
    work : Work
        Scratch (``resid``, ``block``, ``rhs``; ``nu`` may be ``work.nu``).
    tau : ndarray, shape (≥ N,)
        Output joint torques τ [N·m] (leading N entries; may be ``work.tau``).

    It takes no slice (a view needs reference counting, :func:`linearized_rate`).
    """
    n_j = th_idx.shape[0]
    n_f = fl_all.shape[0]
    r = work.resid
    for i in range(mass.shape[0]):
        r[i] = -bias[i] - mass[i, 0] * base_acc_x - mass[i, 1] * base_acc_y
    aff = work.block
    rhs = work.rhs
    for i in range(n_f):
        fi = fl_all[i]
        acc = r[fi]
        for j in range(n_j):
            acc -= mass[fi, th_idx[j]] * nu[j]
        rhs[i] = acc
        for j in range(n_f):
            aff[i, j] = mass[fi, fl_all[j]]
    spd_solve(aff, rhs, n_f)
    qdd_f = rhs
    for j in range(n_j):
        tj = th_idx[j]
        acc = -r[tj]
        for k in range(n_j):
            acc += mass[tj, th_idx[k]] * nu[k]
        for i in range(n_f):
            acc += mass[tj, fl_all[i]] * qdd_f[i]
        tau[j] = acc
    qdd[0] = base_acc_x
    qdd[1] = base_acc_y
    for j in range(n_j):
        qdd[th_idx[j]] = nu[j]
    for i in range(n_f):
        qdd[fl_all[i]] = qdd_f[i]


@njit(cache=True, error_model="numpy", inline="always")  # inlined: see dynamics_kernel_inline
def plant_acceleration(mass, bias, base_acc_x, base_acc_y, tau, th_idx, qdd, work):
    """Forward dynamics of the unprescribed coordinates under joint torques ``tau`` (eq. 5) and the base
    acceleration [m/s²]; ``work``: scratch (``block``, ``rhs``)."""
    n = mass.shape[0]
    nu_ = n - 2
    a = work.block
    rhs = work.rhs
    for i in range(nu_):
        rhs[i] = -bias[i + 2] - mass[i + 2, 0] * base_acc_x - mass[i + 2, 1] * base_acc_y
        for j in range(nu_):
            a[i, j] = mass[i + 2, j + 2]
    for j in range(th_idx.shape[0]):
        rhs[th_idx[j] - 2] += tau[j]
    spd_solve(a, rhs, nu_)
    sol = rhs
    qdd[0] = base_acc_x
    qdd[1] = base_acc_y
    for i in range(nu_):
        qdd[i + 2] = sol[i]


@njit(cache=True, error_model="numpy", inline="always")
def _rigid_torque_into(law, t_ref, arm, q, qd, mass, bias, jac, ee, frame, tau):
    """:func:`rigid_inverse_dynamics` into ``tau[:N]``, with the other arrays as scratch (shapes of ``make_work``)."""
    th_idx = arm.theta_index
    n_j = th_idx.shape[0]
    q[:] = 0.0
    qd[:] = 0.0
    q[0], q[1], qd[0], qd[1] = t_ref[0], t_ref[1], t_ref[2], t_ref[3]
    for j in range(n_j):
        q[th_idx[j]] = t_ref[6 + j]
        qd[th_idx[j]] = t_ref[6 + n_j + j]
    dynamics_kernel_inline(q, qd, arm, law.payload, mass, bias, jac, ee, frame)
    for j in range(n_j):
        tj = th_idx[j]
        acc = bias[tj] + mass[tj, 0] * t_ref[4] + mass[tj, 1] * t_ref[5]
        for k in range(n_j):
            acc += mass[tj, th_idx[k]] * t_ref[6 + 2 * n_j + k]
        tau[j] = acc


@njit(cache=True, error_model="numpy")
def rigid_inverse_dynamics(law, t_ref, arm):
    """τ = M_θθ θ̈_d + M_θb ẍ_b + h_θ of the rigid arm (δ = δ̇ = 0) in the motion of a reference row, carrying
    ``law.payload``, shape (N,).

    The finite-element model with the links undeformed is exactly a rigid arm with the same
    distributed mass, hubs and payload, whatever its element count.

    Parameters
    ----------
    t_ref : ndarray, shape (6 + 3 N,)
        Base (x, y, ẋ, ẏ, ẍ, ÿ) then θ_d, θ̇_d, θ̈_d: the motion whose joint accelerations are produced.
    arm : ArmArrays
    """
    n = 2 + arm.theta_index.shape[0] + arm.flexural_index.shape[0]
    tau = np.empty(arm.theta_index.shape[0])
    _rigid_torque_into(law, t_ref, arm, np.empty(n), np.empty(n), np.empty((n, n)), np.empty(n), np.empty((2, n)),
                       np.empty(4), np.empty((3, n)), tau)
    return tau


@njit(cache=True, error_model="numpy", inline="always")
def _table_torque_into(law, t, tau):
    """The feed-forward torque of ``law``'s table at time ``t`` [s] into ``tau[:N]``, linear between rows.

    Outside the table the end rows hold (the table spans the run; see ``ControlLaw.ff_end_s``).
    """
    table = law.ff_torque_nm
    k = table.shape[0]
    s = (t - law.ff_t0_s) / law.ff_dt_s
    if s <= 0.0 or s >= k - 1:
        i = 0 if s <= 0.0 else k - 1
        for j in range(table.shape[1]):
            tau[j] = table[i, j]
        return
    i = int(s)
    w = s - i
    for j in range(table.shape[1]):
        tau[j] = (1.0 - w) * table[i, j] + w * table[i + 1, j]


@njit(cache=True, error_model="numpy", inline="always")
def _joint_pd_into(law, t_ref, q, qd, th_idx, tau):
    """The joint PD of a measured-state law subtracted from ``tau[:N]``: τ −= K_p (θ − θ_d) + K_d (θ̇ − θ̇_d)."""
    n_j = th_idx.shape[0]
    for j in range(n_j):
        tj = th_idx[j]
        tau[j] -= law.kp[j] * (q[tj] - t_ref[6 + j]) + law.kd[j] * (qd[tj] - t_ref[6 + n_j + j])


@njit(cache=True, error_model="numpy")
def measured_state_torque(law, t, t_ref, q, qd, arm):
    """Torque of a feed-forward + joint PD law: what a servo drive runs on its own encoder.

    τ = τ_ff(t) − K_p (θ − θ_d) − K_d (θ̇ − θ̇_d), with τ_ff the rigid arm's inverse dynamics of the
    desired motion (:mod:`dlcc.controllers.joint_pd`) or the finite-element model's feed-forward
    table (:mod:`dlcc.controllers.fe_feedforward_pd`). Reads only the joint encoders.

    Parameters
    ----------
    law : ControlLaw
    t : float
        Time [s] (the feed-forward table's argument).
    t_ref : ndarray, shape (6 + 3 N,)
        Base (x, y, ẋ, ẏ, ẍ, ÿ) then θ_d, θ̇_d, θ̈_d at t.
    q, qd : ndarray, shape (n,)
        Measured generalized coordinates and rates.
    arm : ArmArrays
        The controller's model (its rigid part for the rigid feed-forward).

    Returns
    -------
    ndarray, shape (N,)
        Joint torques [N·m].
    """
    if law.kind == FE_FEEDFORWARD_PD:
        tau = np.empty(arm.theta_index.shape[0])
        _table_torque_into(law, t, tau)
    else:
        tau = rigid_inverse_dynamics(law, t_ref, arm)
    _joint_pd_into(law, t_ref, q, qd, arm.theta_index, tau)
    return tau


@njit(cache=True, error_model="numpy")
def control_torque(law, t, t_ref, q, qd, arm):
    """Joint torque of ``law`` at the measured state (q, q̇): what runs on MuJoCo, or on hardware.

    ``t`` [s] is the time of the reference row ``t_ref``. ``arm`` is the controller's model
    (:attr:`fem_model.arm.ArmModel.arrays`; its payload is ``law.payload``, not ``arm.payload``);
    feedback linearization uses all of it, the rigid feed-forward only its rigid part, the
    finite-element feed-forward none (its table was computed on that model beforehand).

    Returns
    -------
    ndarray, shape (N,)
    """
    if law.kind != FEEDBACK_LINEARIZATION:
        return measured_state_torque(law, t, t_ref, q, qd, arm)
    th_idx = arm.theta_index
    n_j = th_idx.shape[0]
    work = make_work(q.shape[0])  # once per control period (not in a right-hand side)
    dynamics_kernel(q, qd, arm, law.payload, work.mass, work.bias, work.jac, work.ee, work.frame)
    tau = np.empty(n_j)
    _nu(law, t_ref, q, qd, th_idx, n_j, work.nu)
    feedback_linearization(work.mass, work.bias, t_ref[4], t_ref[5], work.nu, th_idx, arm.flexural_index, work.qdd,
                           work, tau)
    return tau


@njit(cache=True, error_model="numpy")
def control_torques(law, t_s, t_refs, qs, qds, arm, out):
    """:func:`control_torque` at many instants, into ``out``: one compiled call instead of one per instant.

    A call from Python costs about 3.6 µs of dispatch and allocation; the MuJoCo rollouts of the drive laws report
    their torque, and take their set-points, at every 0.5 ms control instant (6,500 of them in a case-2 run).

    Parameters
    ----------
    law, arm : as :func:`control_torque`
    t_s : ndarray, shape (k,)
        Times [s].
    t_refs : ndarray, shape (k, 6 + 3 N)
        The reference rows at ``t_s``.
    qs, qds : ndarray, shape (k, n)
        Measured generalized coordinates and rates.
    out : ndarray, shape (k, N)
        Joint torques [N·m], written.
    """
    for i in range(t_s.shape[0]):
        tau = control_torque(law, t_s[i], t_refs[i], qs[i], qds[i], arm)
        for j in range(tau.shape[0]):
            out[i, j] = tau[j]


@njit(cache=True, error_model="numpy", inline="always")
def _nu(law, t_ref, q, qd, th_idx, n_j, out):
    """New input ν of eq. 10 (kd = λ1, kp = λ2), into the leading N entries of ``out``."""
    for j in range(n_j):
        ti = th_idx[j]
        out[j] = t_ref[6 + 2 * n_j + j] - law.kd[j] * (qd[ti] - t_ref[6 + n_j + j]) \
            - law.kp[j] * (q[ti] - t_ref[6 + j])


@njit(cache=True, error_model="numpy", inline="always")
def _load_state(t_ref, y, q, qd):
    """The plant's q and q̇: the base from the reference row, the rest from the state y (arrays, not ``work``:
    an inlined function that takes a structure brings its reference counting back)."""
    m_u = q.shape[0] - 2
    q[0] = t_ref[0]
    q[1] = t_ref[1]
    qd[0] = t_ref[2]
    qd[1] = t_ref[3]
    for i in range(m_u):
        q[i + 2] = y[i]
        qd[i + 2] = y[m_u + i]


@njit(cache=True, error_model="numpy", inline="always")
def _store_rate(qd, qdd, dy):
    """The state derivative [q̇', q̈'] of the unprescribed coordinates into ``dy``."""
    m_u = qd.shape[0] - 2
    for i in range(m_u):
        dy[i] = qd[i + 2]
        dy[m_u + i] = qdd[i + 2]


@njit(cache=True, error_model="numpy", _nrt=False)
def linearized_rate(mode, t, t_ref, y, law, arm, payload, work, dy):
    """:func:`closed_loop_rate` under the paper's law on its own model (``law.matched``), calling nothing.

    Every function it uses is inlined, and it is compiled without numba's reference counting (``_nrt=False``,
    as numba compiles some of its own helpers): it allocates nothing and keeps no array, and the arrays it
    is handed outlive the call. A compiled function that calls another one with the model's structures
    keeps the reference counting of every array in them (numba cannot prove that the callee leaves them
    alone): about 90 atomic operations per right-hand side through :func:`system_rate`, 40 % of its time
    (counted with gdb); numba's pruning left 22 here (11 increments, 11 decrements, in the LLVM IR), which
    ``_nrt=False`` removes. The integrators call this one directly at their stages (:func:`dlcc.rate_kinds.rate_kind`):
    0.44 µs per right-hand side at one element per link (0.52 µs with the reference counts) against 0.93 µs
    through :func:`system_rate` (``benchmarks/bench.py --kernels``), with bit-identical results (tested).
    Parameters: :func:`closed_loop_rate`'s, after ``mode`` (0, unused: the signature of :data:`dlcc.rate_kinds.RATES`).
    """
    q, qd, qdd, mass, bias = work.q, work.qd, work.qdd, work.mass, work.bias
    _load_state(t_ref, y, q, qd)
    dynamics_kernel_inline(q, qd, arm, payload, mass, bias, work.jac, work.ee, work.frame)
    th_idx = arm.theta_index
    n_j = th_idx.shape[0]
    _nu(law, t_ref, q, qd, th_idx, n_j, work.nu)
    feedback_linearization(mass, bias, t_ref[4], t_ref[5], work.nu, th_idx, arm.flexural_index, qdd, work, work.tau)
    _store_rate(qd, qdd, dy)


@njit(cache=True, error_model="numpy", _nrt=False)
def measured_rate(mode, t, t_ref, y, law, arm, payload, work, dy):
    """:func:`closed_loop_rate` under a law on the measured joint state (``joint_pd``, ``fe_feedforward_pd``),
    calling nothing, allocating nothing and without reference counting (:func:`linearized_rate` on why). Under the
    zero-gain joint PD it is also the rigid open loop, :func:`system_rate`'s mode 1 (:func:`dlcc.rate_kinds.rate_kind`).

    The torque (:func:`measured_state_torque`) is computed first, with the rigid arm's inverse dynamics in
    work arrays that nothing reads afterwards (``resid`` and ``rhs`` its q and q̇, ``block`` its M, ``nu`` its
    bias) or that the plant's evaluation then overwrites (``jac``, ``ee``, ``frame``, and ``block`` and ``rhs``
    in the forward dynamics). Parameters: :func:`closed_loop_rate`'s, after ``mode`` (0 or 1, unused: the signature
    of :data:`dlcc.rate_kinds.RATES`).
    """
    q, qd, tau = work.q, work.qd, work.tau
    _load_state(t_ref, y, q, qd)
    th_idx = arm.theta_index
    if law.kind == FE_FEEDFORWARD_PD:
        _table_torque_into(law, t, tau)
    else:
        _rigid_torque_into(law, t_ref, arm, work.resid, work.rhs, work.block, work.nu, work.jac, work.ee, work.frame,
                           tau)
    _joint_pd_into(law, t_ref, q, qd, th_idx, tau)
    dynamics_kernel_inline(q, qd, arm, payload, work.mass, work.bias, work.jac, work.ee, work.frame)
    plant_acceleration(work.mass, work.bias, t_ref[4], t_ref[5], tau, th_idx, work.qdd, work)
    _store_rate(qd, work.qdd, dy)


@njit(cache=True, error_model="numpy", inline="always")  # inlined into system_rate: no extra call in the RK stages
def closed_loop_rate(t, t_ref, y, law, arm, payload, work, dy):
    """State derivative of the closed loop at one instant, into ``dy``; also leaves τ, q, q̇, q̈ and the tip.

    Parameters
    ----------
    t : float
        Time [s].
    t_ref : ndarray, shape (6 + 3 N,)
        Base (x, y, ẋ, ẏ, ẍ, ÿ) then θ_d, θ̇_d, θ̈_d at t.
    y : ndarray, shape (2 (n − 2),)
        State [q', q̇'] of the unprescribed coordinates.
    law : ControlLaw
        The controller (:mod:`dlcc.controllers`).
    arm : ArmArrays
        The plant, carrying ``payload`` (``arm.payload``, or a nominal arm's).
    work : Work
        Scratch arrays, left holding the plant's state at t and the torque in ``work.tau[:N]`` (outputs).
    dy : ndarray, shape (2 (n − 2),)
        Output: the state derivative [q̇', q̈'].
    """
    # The same arithmetic as linearized_rate and measured_rate (bit for bit, tested), through the
    # kernel's own function: what links those into a compiled function has their code generated again there
    # (each inlines the kernel), so only the integrators, which call them at their stages, take them in.
    q, qd, qdd, mass, bias = work.q, work.qd, work.qdd, work.mass, work.bias
    _load_state(t_ref, y, q, qd)
    th_idx = arm.theta_index
    n_j = th_idx.shape[0]
    if law.kind == FEEDBACK_LINEARIZATION and law.matched:
        dynamics_kernel(q, qd, arm, payload, mass, bias, work.jac, work.ee, work.frame)
        _nu(law, t_ref, q, qd, th_idx, n_j, work.nu)
        feedback_linearization(mass, bias, t_ref[4], t_ref[5], work.nu, th_idx, arm.flexural_index, qdd, work,
                               work.tau)
    else:
        if law.kind == FEEDBACK_LINEARIZATION:  # told another payload: eq. 9 on its own model, in this scratch
            dynamics_kernel(q, qd, arm, law.payload, mass, bias, work.jac, work.ee, work.frame)
            _nu(law, t_ref, q, qd, th_idx, n_j, work.nu)
            feedback_linearization(mass, bias, t_ref[4], t_ref[5], work.nu, th_idx, arm.flexural_index, qdd, work,
                                   work.tau)
        else:  # a measured-state law (measured_state_torque), in this scratch
            if law.kind == FE_FEEDFORWARD_PD:
                _table_torque_into(law, t, work.tau)
            else:
                rigid_feedforward_into(t_ref, law, arm, work)
            _joint_pd_into(law, t_ref, q, qd, th_idx, work.tau)
        dynamics_kernel(q, qd, arm, payload, mass, bias, work.jac, work.ee, work.frame)
        plant_acceleration(mass, bias, t_ref[4], t_ref[5], work.tau, th_idx, qdd, work)
    _store_rate(qd, qdd, dy)


@njit(cache=True, error_model="numpy")
def closed_loop_step(t, t_ref, y, law, arm, payload, work):
    """:func:`closed_loop_rate` into fresh arrays: returns (dy, τ), shapes (2 (n − 2),) and (N,)."""
    dy = np.empty(y.shape[0])
    closed_loop_rate(t, t_ref, y, law, arm, payload, work, dy)
    return dy, work.tau[:arm.theta_index.shape[0]].copy()


#: How the joint torques are produced (``mode`` of :func:`system_rate`).
MODES = {"closed_loop": 0, "rigid_feedforward": 1, "fe_feedforward": 2}


@njit(cache=True, error_model="numpy")
def rigid_feedforward(t_ref, law, arm):
    """Open-loop torque of rigid-link inverse dynamics of the desired motion (the paper's ref. [9] approach).

    τ = M_θθ θ̈_d + M_θb ẍ_b + h_θ evaluated on the reference, carrying ``law.payload``
    (:func:`rigid_inverse_dynamics`).
    """
    return rigid_inverse_dynamics(law, t_ref, arm)


@njit(cache=True, error_model="numpy")
def rigid_feedforward_into(t_ref, law, arm, work):
    """:func:`rigid_feedforward` into ``work.tau[:N]``, allocating nothing: the rigid arm's state, M and bias
    in ``work``'s ``resid``, ``rhs``, ``block`` and ``nu``, and its kinematics in ``jac``, ``ee`` and ``frame``, which
    the plant's evaluation overwrites after it (:func:`system_rate`, mode 1)."""
    _rigid_torque_into(law, t_ref, arm, work.resid, work.rhs, work.block, work.nu, work.jac, work.ee, work.frame,
                       work.tau)


@njit(cache=True, error_model="numpy")
def system_rate(mode, t, t_ref, y, law, arm, payload, work, dy):
    """State derivative of the arm under one of the torque sources of :data:`MODES`, into ``dy``.

    * 0, closed loop: :func:`closed_loop_rate` under ``law``.
    * 1, rigid feed-forward: τ(t) from :func:`rigid_feedforward`, no feedback.
    * 2, finite-element feed-forward: the state is [y_nominal, y_plant]; a nominal arm carrying
      ``law.payload`` runs the closed loop under ``law`` (feedback linearization: its torque is the
      FE inverse dynamics of the desired joint motion) and that torque drives the plant open loop.

    ``payload`` is ``arm.payload``, unused (the signature of :data:`dlcc.rate_kinds.RATES`: the plant's payload
    is ``arm``'s).

    Allocates nothing (the integrator's stages write straight into their rows; the paper's law told another
    payload and the feed-forward torques are computed in ``work``'s scratch). Afterwards
    ``work.tau[:N]`` is the torque applied to the plant and the work arrays hold the plant's q, q̇, q̈
    and tip.
    """
    if mode == 0:
        closed_loop_rate(t, t_ref, y, law, arm, arm.payload, work, dy)
        return
    q, qd, qdd = work.q, work.qd, work.qdd
    n = q.shape[0]
    m_u = n - 2
    off = 0
    if mode == 1:
        rigid_feedforward_into(t_ref, law, arm, work)
    else:
        closed_loop_rate(t, t_ref, y[: 2 * m_u], law, arm, law.payload, work, dy[: 2 * m_u])
        off = 2 * m_u
    q[0], q[1], qd[0], qd[1] = t_ref[0], t_ref[1], t_ref[2], t_ref[3]
    for i in range(m_u):
        q[i + 2] = y[off + i]
        qd[i + 2] = y[off + m_u + i]
    dynamics_kernel(q, qd, arm, arm.payload, work.mass, work.bias, work.jac, work.ee, work.frame)
    plant_acceleration(work.mass, work.bias, t_ref[4], t_ref[5], work.tau, arm.theta_index, qdd, work)
    for i in range(m_u):
        dy[off + i] = qd[i + 2]
        dy[off + m_u + i] = qdd[i + 2]


@njit(cache=True, error_model="numpy")
def system_step(mode, t, t_ref, y, law, arm, work):
    """:func:`system_rate` into fresh arrays, for callers outside the integrator.

    Returns
    -------
    dy : ndarray, shape (len(y),)
    tau : ndarray, shape (N,)
        Torque applied to the plant; the work arrays hold the plant's q, q̇, q̈, tip.
    """
    dy = np.empty(y.shape[0])
    system_rate(mode, t, t_ref, y, law, arm, arm.payload, work, dy)
    return dy, work.tau[:arm.theta_index.shape[0]].copy()
