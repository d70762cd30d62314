"""Closed-loop simulation of the arm along the path (paper sections 3 and 5).

:func:`simulate` integrates the closed loop of :mod:`dlcc.control` from the
desired initial state (joints on the reference, links undeformed and at rest)
with scipy's DOP853 (explicit Runge–Kutta of order 8). An explicit method is
chosen on purpose: the clamped link modes are undamped unless the case adds
damping, and an implicit stiff solver would damp that ringing numerically.
The integration restarts at every time where the reference acceleration jumps
(trapezoidal speed profiles), so no step straddles a discontinuity.

A run whose links deflect by more than ``divergence_deflection_fraction`` of
their length (the linear small-deflection model is void there) or whose state
stops being finite is stopped and returned with status ``"diverged"``, the
time and the offending link — never with NaNs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from dlcc.control import closed_loop_step
from dlcc.problem import Problem
from fem_model.arm import ArmModel


@dataclass(frozen=True)
class SimulationResult:
    """One closed-loop run on the output grid.

    Attributes
    ----------
    status : str
        ``"completed"`` or ``"diverged"``.
    message : str
        Empty, or what went wrong and when.
    payload_kg, controller_payload_kg : float
        Payload carried, and payload the controller's model assumes.
    t_s : ndarray, shape (k,)
    q, qd, qdd : ndarray, shape (k, n_q)
        Generalized coordinates, rates and accelerations.
    torque_nm : ndarray, shape (k, N)
        Joint torques τ of eq. 9.
    upper_bound_nm, lower_bound_nm : ndarray, shape (k, N)
        Motor bounds U± = ±k1 − k2 θ̇ (eq. 14).
    tip_m, desired_tip_m : ndarray, shape (k, 2)
    base_force_n : ndarray, shape (k, 2)
        Force the base must apply to follow its path (row 1 of eq. 1, in x and y).
    wall_time_s : float
    n_rhs : int
        Right-hand-side evaluations.
    """

    status: str
    message: str
    payload_kg: float
    controller_payload_kg: float
    t_s: np.ndarray = field(repr=False)
    q: np.ndarray = field(repr=False)
    qd: np.ndarray = field(repr=False)
    qdd: np.ndarray = field(repr=False)
    torque_nm: np.ndarray = field(repr=False)
    upper_bound_nm: np.ndarray = field(repr=False)
    lower_bound_nm: np.ndarray = field(repr=False)
    tip_m: np.ndarray = field(repr=False)
    desired_tip_m: np.ndarray = field(repr=False)
    base_force_n: np.ndarray = field(repr=False)
    wall_time_s: float = 0.0
    n_rhs: int = 0

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    @property
    def deviation_m(self) -> np.ndarray:
        """Tip minus desired tip [m], shape (k, 2)."""
        return self.tip_m - self.desired_tip_m

    @property
    def deviation_norm_m(self) -> np.ndarray:
        """|tip − desired| [m], shape (k,) (the paper's Def)."""
        return np.hypot(*self.deviation_m.T)

    @property
    def peak_deviation_m(self) -> float:
        return float(self.deviation_norm_m.max())

    @property
    def torque_usage(self) -> np.ndarray:
        """|τ − (U⁺ + U⁻)/2| / ((U⁺ − U⁻)/2) = |τ + k2 θ̇| / k1, shape (k, N).

        1 on a bound; the torque is within U± exactly when this is ≤ 1.
        """
        mid = 0.5 * (self.upper_bound_nm + self.lower_bound_nm)
        half = 0.5 * (self.upper_bound_nm - self.lower_bound_nm)
        return np.abs(self.torque_nm - mid) / half


def _flex_tip_index(arm: ArmModel) -> np.ndarray:
    """Positions in the state vector y of each link's tip deflection dof."""
    return np.array([arm.link_flex_slice(i).stop - 2 - 2 for i in range(arm.n_links)])


def simulate(
    problem: Problem,
    payload_kg: float,
    controller_payload_kg: float | None = None,
    arm: ArmModel | None = None,
) -> SimulationResult:
    """Simulate the closed loop carrying ``payload_kg``.

    Parameters
    ----------
    problem : Problem
    payload_kg : float
        Payload at the tip [kg] (0 for the paper's no-load run).
    controller_payload_kg : float, optional
        Payload assumed by the controller's model; default: the true payload.
    arm : ArmModel, optional
        Plant model to use instead of ``problem.arm`` with the payload (for studies).

    Returns
    -------
    SimulationResult
    """
    start = time.perf_counter()
    plant = arm if arm is not None else problem.arm_with_payload(payload_kg)
    ctrl_kg = payload_kg if controller_payload_kg is None else float(controller_payload_kg)
    ctrl = problem.arm_with_payload(ctrl_kg)
    ctrl_payload = ctrl.packed[-1]
    matched = bool(np.array_equal(ctrl_payload, plant.packed[-1]))
    packed = plant.packed
    fl_all = plant.flexural_index.astype(np.int64)
    n = plant.n_q
    n_j = plant.n_links
    lam1, lam2 = problem.case.control.lambda1, problem.case.control.lambda2
    work = (np.empty(n), np.empty(n), np.empty(n), np.empty((n, n)), np.empty(n), np.empty((2, n)),
            np.empty(4))
    base_path, reference = problem.base_path, problem.reference
    ref = np.empty(6 + 3 * n_j)
    counter = [0]

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        counter[0] += 1
        ref[:6] = base_path.at(t)
        ref[6:] = reference.at(t).ravel()
        return closed_loop_step(ref, y, lam1, lam2, ctrl_payload, matched, *packed, fl_all, *work)[0]

    sim = problem.case.simulation
    tip_idx = _flex_tip_index(plant)
    limits = sim.divergence_deflection_fraction * np.array([s.length_m for s in plant.links])

    def blow_up(t: float, y: np.ndarray) -> float:
        v = np.abs(y[tip_idx]) / limits
        return 1.0 - float(np.max(v)) if np.all(np.isfinite(y)) else -1.0

    blow_up.terminal = True  # type: ignore[attr-defined]

    t_grid = problem.t_s
    y = np.zeros(2 * (n - 2))
    th = plant.theta_index - 2
    y[th] = problem.joint_ref[0, 0]
    y[(n - 2) + th] = problem.joint_ref[0, 1]
    edges = [0.0, *problem.breakpoints_s, problem.duration_s]
    ys, status, message = [y[None, :]], "completed", ""
    for t_a, t_b in zip(edges[:-1], edges[1:]):
        t_eval = t_grid[(t_grid > t_a) & (t_grid <= t_b)]
        sol = solve_ivp(rhs, (t_a, t_b), ys[-1][-1] if ys[-1].ndim == 2 else ys[-1], method="DOP853",
                        t_eval=t_eval, rtol=sim.rtol, atol=sim.atol, events=blow_up)
        if sol.y.shape[1]:
            ys.append(sol.y.T)
        if sol.status == 1 or not sol.success:
            t_fail = float(sol.t_events[0][0]) if sol.status == 1 else float(sol.t[-1])
            y_fail = sol.y_events[0][0] if sol.status == 1 else sol.y[:, -1]
            status = "diverged"
            message = _divergence_message(plant, y_fail, t_fail, limits, tip_idx, sol.message)
            break
        y_last = sol.y[:, -1] if sol.y.shape[1] else ys[-1][-1]
        ys[-1] = ys[-1] if ys[-1].ndim == 2 else ys[-1][None, :]
        if sol.y.shape[1] == 0:
            ys.append(y_last[None, :])
    states = np.concatenate([s if s.ndim == 2 else s[None, :] for s in ys])
    # de-duplicate a repeated sample at a restart (empty t_eval segment)
    k = min(len(states), len(t_grid))
    result = _outputs(problem, plant, ctrl_payload, matched, states[:k], k)
    return SimulationResult(
        status=status, message=message, payload_kg=float(payload_kg), controller_payload_kg=ctrl_kg,
        **result, wall_time_s=time.perf_counter() - start, n_rhs=counter[0])


def _divergence_message(arm: ArmModel, y: np.ndarray, t: float, limits: np.ndarray,
                        tip_idx: np.ndarray, solver_message: str) -> str:
    if not np.all(np.isfinite(y)):
        return f"the simulation diverged at t = {t:.4g} s: the state is no longer finite ({solver_message})"
    ratio = np.abs(y[tip_idx]) / limits
    i = int(np.argmax(ratio))
    if ratio[i] < 0.999:
        return f"the integrator failed at t = {t:.4g} s: {solver_message}"
    return (f"the internal (flexural) dynamics diverged at t = {t:.4g} s: link {i + 1} tip deflection "
            f"{y[tip_idx[i]]:.4g} m exceeds {limits[i]:.4g} m, the range of the small-deflection model")


def _outputs(problem: Problem, plant: ArmModel, ctrl_payload: np.ndarray, matched: bool,
             states: np.ndarray, k: int) -> dict:
    """Recompute τ, q̈, tip and base force at the output samples from the states."""
    n = plant.n_q
    n_j = plant.n_links
    lam1, lam2 = problem.case.control.lambda1, problem.case.control.lambda2
    fl_all = plant.flexural_index.astype(np.int64)
    q_out = np.empty((k, n))
    qd_out = np.empty((k, n))
    qdd_out = np.empty((k, n))
    tau = np.empty((k, n_j))
    tip = np.empty((k, 2))
    force = np.empty((k, 2))
    q, qd, qdd = np.empty(n), np.empty(n), np.empty(n)
    mass, bias, jac, ee = np.empty((n, n)), np.empty(n), np.empty((2, n)), np.empty(4)
    ref = np.empty(6 + 3 * n_j)
    base_mass = plant.base_mass_kg
    for i in range(k):
        ref[:6] = problem.base_ref[i]
        ref[6:] = problem.joint_ref[i].ravel()
        _, tau_i = closed_loop_step(ref, states[i], lam1, lam2, ctrl_payload, matched, *plant.packed,
                                    fl_all, q, qd, qdd, mass, bias, jac, ee)
        q_out[i], qd_out[i], qdd_out[i], tau[i] = q, qd, qdd, tau_i
        tip[i] = ee[:2]
        force[i] = mass[:2] @ qdd + bias[:2] + base_mass * ref[4:6]
    joint_rate = qd_out[:, plant.theta_index]
    k1, k2 = problem.stall_torque_nm, problem.speed_coefficient_nm_s_rad
    return dict(t_s=problem.t_s[:k].copy(), q=q_out, qd=qd_out, qdd=qdd_out, torque_nm=tau,
                upper_bound_nm=k1 - k2 * joint_rate, lower_bound_nm=-k1 - k2 * joint_rate,
                tip_m=tip, desired_tip_m=problem.desired_tip_m[:k].copy(), base_force_n=force)
