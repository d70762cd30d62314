"""Closed-loop simulation of the arm along the path (paper sections 3 and 5).

:func:`simulate` integrates the closed loop of :mod:`dlcc.control` from the
desired initial state (joints on the reference, links undeformed and at rest)
with a compiled embedded Runge–Kutta integrator of :mod:`dlcc.integrator` (Dormand–Prince 8(5,3) by
default, ``[simulation] method``).
An explicit method is chosen on purpose: the clamped link modes are undamped
unless the case adds damping, and an implicit stiff solver would damp that
ringing numerically. The integration restarts at every time where the
reference acceleration jumps (trapezoidal speed profiles).

A run whose links deflect by more than ``divergence_deflection_fraction`` of
their length (the linear small-deflection model is void there) or whose state
stops being finite is stopped and returned with status ``"diverged"``, the
time and the offending link — never with NaNs.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field, replace
from enum import StrEnum

import numpy as np

from dlcc.control import MODES
from dlcc.controllers import (
    ControlLaw,
    control_law,
    feedback_linearization,
    feedforward_failure,
    module_of,
    own_model_run,
)
from dlcc.controllers.law import JOINT_PD, without_table
from dlcc.integrator import (
    INTEGRATORS,
    STATUS_DIVERGED,
    STATUS_DONE,
    STATUS_NOT_FINITE,
    STATUS_STEP_TOO_SMALL,
    STATUS_TOO_MANY_STEPS,
    Outputs,
    StepControl,
    closed_loop_outputs,
)
from dlcc.parallel import thread_map
from dlcc.problem import Problem
from fem_model.arm import ArmModel

#: Safety cap on accepted steps per segment (a run needing more is reported, not hung).
MAX_STEPS = 5_000_000


class RunStatus(StrEnum):
    """How a simulation ended (a ``str``: compares equal to, and serializes as, its value)."""

    COMPLETED = "completed"
    #: Left the small-deflection range, stopped being finite, or the controller's feed-forward ended.
    DIVERGED = "diverged"
    #: Needed more than :data:`MAX_STEPS` steps in a segment (stopped, not hung).
    STEP_LIMIT = "step_limit"
    #: Read back from a run log whose record of the run's end is missing (a truncated log).
    UNKNOWN = "unknown"


class TorqueSource(StrEnum):
    """Where a run's joint torques came from (``SimulationResult.control``)."""

    CLOSED_LOOP = "closed_loop"
    RIGID_FEEDFORWARD = "rigid_feedforward"
    FE_FEEDFORWARD = "fe_feedforward"
    MUJOCO_CLOSED_LOOP = "mujoco_closed_loop"
    MUJOCO_JOINT_SERVO = "mujoco_joint_servo"
    MUJOCO_TORQUE_REPLAY = "mujoco_torque_replay"


@dataclass(frozen=True)
class SimulationResult:
    """One closed-loop run on the output grid.

    Attributes
    ----------
    status : RunStatus
    message : str
        Empty, or what went wrong and when.
    payload_kg, controller_payload_kg : float
        Payload carried, and payload the controller's model (or the feed-forward) assumes.
    t_s : ndarray, shape (k,)
        Output times (shorter than the grid when the run stopped early).
    q, qd, qdd : ndarray, shape (k, n_q)
        Generalized coordinates, rates and accelerations.
    torque_nm : ndarray, shape (k, N)
        Joint torques τ of eq. 9.
    upper_bound_nm, lower_bound_nm : ndarray, shape (k, N)
        Motor bounds U± = ±k1 − k2 θ̇ (eq. 14).
    tip_m, desired_tip_m : ndarray, shape (k, 2)
    base_force_n : ndarray, shape (k, 2)
        Force the base must apply to follow its path (row 1 of eq. 1, in x and y).
    desired_theta_rad : ndarray, shape (k, N)
        Desired joint angles θ_d (inverse kinematics of the path, eq. 9's reference).
    wall_time_s : float
    n_rhs : int
        Right-hand-side evaluations (MuJoCo: time steps).
    control : TorqueSource
        Torque source (closed loop, an open-loop baseline, or a MuJoCo run's).
    engine : str
        ``"analytic"`` (this module) or ``"mujoco"`` (:mod:`mujoco_sim.simulate`).
    extras : dict
        Engine-specific diagnostics (MuJoCo: base tracking error, steps, settings).
    """

    status: RunStatus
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
    desired_theta_rad: np.ndarray = field(repr=False)
    wall_time_s: float = 0.0
    n_rhs: int = 0
    control: TorqueSource = TorqueSource.CLOSED_LOOP
    engine: str = "analytic"
    extras: dict = field(default_factory=dict, repr=False)

    @property
    def completed(self) -> bool:
        return self.status == RunStatus.COMPLETED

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


def _tip_state_index(arm: ArmModel) -> np.ndarray:
    """Positions in the state y = [q', q̇'] of each link's tip deflection dof."""
    return np.array([arm.link_flex_slice(i).stop - 2 - 2 for i in range(arm.n_links)], dtype=np.int64)


def simulate(
    problem: Problem,
    payload_kg: float,
    controller_payload_kg: float | None = None,
    arm: ArmModel | None = None,
    control: str = "closed_loop",
    law: ControlLaw | None = None,
) -> SimulationResult:
    """Simulate the arm carrying ``payload_kg`` under closed-loop control or an open-loop torque.

    Parameters
    ----------
    problem : Problem
    payload_kg : float
        Payload at the tip [kg] (0 for the paper's no-load run).
    controller_payload_kg : float, optional
        Payload assumed by the controller's model; default: the true payload.
    arm : ArmModel, optional
        Plant model to use instead of ``problem.arm`` with the payload (for studies).
    control : str
        ``"closed_loop"`` (eqs. 9–10), or an open-loop baseline: ``"rigid_feedforward"`` (rigid-link
        inverse dynamics of the desired motion with ``controller_payload_kg``) or ``"fe_feedforward"``
        (the finite-element model's torques for ``controller_payload_kg``, see
        :func:`dlcc.control.system_step`).
    law : ControlLaw, optional
        Controller to use instead of the case's (a controller's own offline model runs).

    Returns
    -------
    SimulationResult
    """
    start = time.perf_counter()
    if control not in MODES:
        raise ValueError(f"control must be one of {sorted(MODES)}, got {control!r}")
    mode = MODES[control]
    if law is None and arm is None and mode == 0 and controller_payload_kg in (None, payload_kg):
        shortcut = own_model_run(problem, payload_kg)  # the controller knows its closed loop on its own model
        if shortcut is not None:
            return replace(shortcut, wall_time_s=time.perf_counter() - start)
    plant = arm if arm is not None else problem.arm_with_payload(payload_kg)
    ctrl_kg = payload_kg if controller_payload_kg is None else float(controller_payload_kg)
    if law is None:
        law = run_law(problem, plant, ctrl_kg, mode)
    n = plant.n_q
    sim = problem.case.simulation
    n_u = 2 * (n - 2)
    copies = 2 if mode == 2 else 1  # mode 2 carries the nominal arm's state before the plant's
    tip_idx = _tip_state_index(plant) + (copies - 1) * n_u
    limits = sim.divergence_deflection_fraction * np.array([s.length_m for s in plant.links])

    options = StepControl(sim.rtol, sim.atol, MAX_STEPS, tip_idx, limits)
    integrate = INTEGRATORS[integration_method(problem.case, control)]
    t_grid = problem.t_s
    states = np.zeros((len(t_grid), copies * n_u))
    th = plant.theta_index - 2
    for c in range(copies):
        states[0, c * n_u + th] = problem.joint_ref[0, 0]
        states[0, c * n_u + (n - 2) + th] = problem.joint_ref[0, 1]
    y = states[0].copy()
    filled, n_rhs, status, message = 1, 0, RunStatus.COMPLETED, ""
    horizon_s = law.ff_end_s  # a feed-forward table that ends early ends the run there
    for seg in problem.segments:
        if seg.t_start_s >= horizon_s:
            break
        t_stop = min(seg.t_end_s, horizon_s)
        sel = np.nonzero((t_grid > seg.t_start_s) & (t_grid <= t_stop))[0]
        code, n_out, t_reached, y, evals = integrate(
            mode, y, seg, t_stop, t_grid[sel], options, law, plant.arrays,
            states[sel[0]:sel[-1] + 1] if len(sel) else states[:0])
        n_rhs += evals
        filled += n_out
        if code != STATUS_DONE:
            status = RunStatus.STEP_LIMIT if code == STATUS_TOO_MANY_STEPS else RunStatus.DIVERGED
            message = _failure_message(code, y, t_reached, limits, tip_idx)
            break
    if status == RunStatus.COMPLETED and horizon_s < problem.duration_s:
        status, message = RunStatus.DIVERGED, feedforward_failure(law, problem)
    k = filled
    outputs = _outputs(problem, plant, law, states[:k], mode)
    return SimulationResult(
        status=status, message=message, payload_kg=float(payload_kg), controller_payload_kg=ctrl_kg,
        **outputs, wall_time_s=time.perf_counter() - start, n_rhs=int(n_rhs), control=TorqueSource(control))


def integration_method(case, control: str = "closed_loop") -> str:
    """The integrator a run of ``case`` under torque source ``control`` uses: ``[simulation] method``, or under
    ``"auto"`` (the default) the controller's for the closed loop (``METHOD`` of its module in
    :mod:`dlcc.controllers`) and DOP853 for the open-loop sources, which no controller's gain makes stiff."""
    method = case.simulation.method
    if method != "auto":
        return method
    return module_of(case.control.type).METHOD if control == "closed_loop" else "dop853"


def simulate_batch(problem: Problem, payloads_kg: list[float], control: str = "closed_loop",
                   workers: int | None = None) -> list[SimulationResult]:
    """Independent runs of ``problem`` at several payloads at once, in order.

    The compiled integrator releases the GIL, so the runs go to ``workers`` threads (default: the CPU
    count) and use every core; an interrupt cancels the queued ones (:func:`dlcc.parallel.thread_map`).
    """
    return thread_map(lambda m: simulate(problem, m, control=control), list(payloads_kg),
                      workers or os.cpu_count() or 1)


def _failure_message(code: int, y: np.ndarray, t: float, limits: np.ndarray, tip_idx: np.ndarray) -> str:
    if code == STATUS_DIVERGED:
        ratio = np.abs(y[tip_idx]) / limits
        i = int(np.argmax(ratio))
        return (f"the internal (flexural) dynamics diverged at t = {t:.4g} s: link {i + 1} tip "
                f"deflection {y[tip_idx[i]]:.4g} m exceeds {limits[i]:.4g} m, the range of the "
                "small-deflection model")
    if code == STATUS_NOT_FINITE:
        return f"the simulation diverged after t = {t:.4g} s: the state between two steps is no longer finite"
    if code == STATUS_STEP_TOO_SMALL:
        what = "the state is no longer finite" if not np.all(np.isfinite(y)) else "the step size vanished"
        return f"the simulation diverged at t = {t:.4g} s: {what}"
    return f"the simulation stopped at t = {t:.4g} s: more than {MAX_STEPS} steps"


def run_law(problem: Problem, plant: ArmModel, controller_payload_kg: float, mode: int = 0) -> ControlLaw:
    """The torque law of a run: the case's controller in closed loop, else what the open-loop source needs.

    * closed loop (mode 0): the case's controller (:func:`dlcc.controllers.control_law`);
    * rigid feed-forward (mode 1): only the payload it computes the rigid inverse dynamics with;
    * FE feed-forward (mode 2): the paper's law on the nominal arm, which carries the controller's
      payload and is its own model, so that its feedback linearization is the exact FE inverse
      dynamics of the desired joint motion.

    The open-loop sources never build the case's controller (whose own model run, for the
    finite-element feed-forward law, would cost a simulation and could end the run early).
    """
    payload = problem.arm_with_payload(controller_payload_kg).arrays.payload
    if mode == MODES["closed_loop"]:
        return control_law(problem, plant, controller_payload_kg)
    if mode == MODES["fe_feedforward"]:
        return feedback_linearization.make_law(problem, feedback_linearization.Spec(), plant, payload
                                               )._replace(matched=True)
    n = plant.n_links
    return without_table(JOINT_PD, np.zeros(n), np.zeros(n), payload, False)


def _outputs(problem: Problem, plant: ArmModel, law: ControlLaw, states: np.ndarray, mode: int = 0) -> dict:
    """Recompute τ, q̈, tip and base force at the output samples from the states."""
    k = len(states)
    n = plant.n_q
    n_j = plant.n_links
    t_ref = problem.reference_rows(k)
    out = Outputs(np.empty((k, n)), np.empty((k, n)), np.empty((k, n)), np.empty((k, n_j)), np.empty((k, 2)),
                  np.empty((k, 2)))
    closed_loop_outputs(mode, problem.t_s[:k], states, t_ref, law, plant.arrays, plant.base_mass_kg, out)
    q, qd, qdd, tau, tip, force = out
    upper, lower = motor_bounds(problem, qd[:, plant.theta_index])
    return dict(t_s=problem.t_s[:k].copy(), q=q, qd=qd, qdd=qdd, torque_nm=tau,
                upper_bound_nm=upper, lower_bound_nm=lower,
                tip_m=tip, desired_tip_m=problem.desired_tip_m[:k].copy(), base_force_n=force,
                desired_theta_rad=problem.joint_ref[:k, 0].copy())


def motor_bounds(problem: Problem, joint_rate_rad_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The motor bounds U± = ±k1 − k2 θ̇ of eq. 14 at the joint rates ``joint_rate_rad_s`` (k, N): (U⁺, U⁻) [N·m]."""
    k1, k2 = problem.stall_torque_nm, problem.speed_coefficient_nm_s_rad
    return k1 - k2 * joint_rate_rad_s, -k1 - k2 * joint_rate_rad_s


def with_motor_bounds(run: SimulationResult, problem: Problem) -> SimulationResult:
    """``run`` judged by the motors of ``problem``: its bounds U± recomputed from its joint rates (eq. 14).

    For a run of another problem whose arm moves alike (:mod:`dlcc.shared_runs`): the motors enter a
    simulation only through these bounds.
    """
    upper, lower = motor_bounds(problem, run.qd[:, problem.arm.theta_index])
    return replace(run, upper_bound_nm=upper, lower_bound_nm=lower)
