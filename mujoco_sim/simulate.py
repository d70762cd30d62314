"""Drive the MuJoCo arm along the case's path with the analytic controller, or replay torques.

Control loop (zero-order hold, period ``control_period_s``, ``timestep_s`` MuJoCo steps inside)
---------------------------------------------------------------------------------------------
At every control instant t_c the MuJoCo state is mapped to the analytic coordinates
(:func:`mujoco_sim.model.analytic_state`) and

* **closed loop**: the joint torques are the case's controller (:mod:`dlcc.controllers`: the paper's
  feedback linearization of eqs. 9–10 by default) evaluated by the same compiled code as the
  analytic simulation (:func:`dlcc.control.control_torque`), with the analytic model (the
  controller's model, carrying the controller's payload) at the measured state and the reference
  θ_d, θ̇_d, θ̈_d, ẍ_b at t_c. A feed-forward + joint PD law (:func:`dlcc.controllers.drive_gains`)
  runs as a servo drive does: the PD on the joint's own encoder at every MuJoCo step (a MuJoCo
  actuator with that stiffness and damping), its set-point τ_ff + K_p θ_d + K_d θ̇_d taken in the
  middle of each control period and held over it;
* **torque replay**: the torques of an analytic run, linearly interpolated at the middle of the
  hold interval, are applied open loop (this separates model differences from control effects);
* **joint servo**: stiff joint servos (:data:`JOINT_SERVO`, integrated implicitly by MuJoCo) make
  the joints follow θ_d(t), updated at every MuJoCo step. This is what eq. 9 achieves exactly on
  its own model (θ̈ = ν with θ(0) = θ_d(0) gives θ ≡ θ_d): the *ideal* closed loop, with the torque
  it needs measured from the actuators, independent of the analytic model.

The open-loop modes and the drive laws need no Python in the step loop: their whole control
sequence is known in advance (the drive's feedback is MuJoCo's own actuator) and runs in one
:func:`mujoco.rollout.rollout` call (:func:`simulate_mujoco_batch` runs several payloads at once,
one thread per core). A law that needs the whole measured state (feedback linearization) steps
from Python once per control period.

Base drive
----------
MuJoCo cannot prescribe a joint's motion. The base slides carry a large armature (default
10⁴ kg, ~4000× the arm) and actuators f = ctrl − M ω² x − 2 M ω ẋ with
ctrl = M (ẍ_ref + 2 ω ẋ_ref + ω² x_ref), ω = 2π·50 rad/s (:func:`mujoco_sim.mjcf.base_drive_mass_kg`),
so the arm's reaction moves the base by ~reaction / (M ω²), micrometres; the tracking error is
measured and reported. The set-point is updated at every step in the open-loop modes and held at
its value in the middle of each control period in the Python-stepped closed loop. The force the base itself must
exert (the analytic model's base force) is the change over the period of the linear momentum of
everything it carries, divided by the period (the slides' armature is a modelling device, not part
of it).

A run whose rod tip deflects by more than ``divergence_deflection_fraction`` of its length or
whose state stops being finite is stopped with status ``"diverged"``, with time and link.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco
import numpy as np

from dlcc.control import control_torque, control_torques
from dlcc.controllers import ControlLaw, control_law, drive_gains, feedforward_failure
from dlcc.errors import DlccError
from dlcc.interpolation import reference_at
from dlcc.problem import Problem, sample_reference
from dlcc.simulation import RunStatus, SimulationResult, TorqueSource
from fem_model.arm import ArmModel
from mujoco_sim.mjcf import BASE_DRIVE_OMEGA, MujocoSettings
from mujoco_sim.model import MujocoArm, analytic_state, build_mujoco_arm

#: Stiffness and damping of the joint servos of ``control="joint_servo"`` [N·m/rad, N·m·s/rad]: a 50 N·m
#: torque then costs 5e-6 rad of tracking error (~0.01 mm at the tip of case 1).
JOINT_SERVO = (1e7, 1e4)

CONTROLS = ("closed_loop", "torque_replay", "joint_servo")


def reference_rows(problem: Problem, t_s: np.ndarray) -> np.ndarray:
    """t_ref rows [x, y, ẋ, ẏ, ẍ, ÿ, θ_d, θ̇_d, θ̈_d] at ``t_s``, shape (k, 6 + 3 N)."""
    value, rate, acc = sample_reference(problem.base_path, problem.reference, t_s)
    return np.concatenate([value[:, :2], rate[:, :2], acc[:, :2], value[:, 2:], rate[:, 2:], acc[:, 2:]],
                          axis=1)


def interpolated_reference_rows(problem: Problem, t_s: np.ndarray) -> np.ndarray:
    """:func:`reference_rows` at many instants, interpolated from the problem's reference segments, shape (k, 6 + 3 N).

    The quintic Hermite interpolation of the analytic integrator (error ~1e-10 at the 0.5 ms sample
    spacing, tested there): evaluating the inverse kinematics at every MuJoCo step would cost more
    than the steps. An instant on a breakpoint belongs to the segment that ends there; instants are clamped to
    [0, duration] (a control instant computed as k × period can exceed the duration by a rounding error).
    """
    t_s = np.clip(np.asarray(t_s, dtype=float), 0.0, problem.duration_s)
    rows = np.empty((len(t_s), 6 + 3 * problem.arm.n_links))
    done = np.zeros(len(t_s), dtype=bool)
    for k, seg in enumerate(problem.segments):
        sel = ~done & (t_s <= seg.t_end_s) & ((t_s >= seg.t_start_s) if k == 0 else (t_s > seg.t_start_s))
        idx = np.nonzero(sel)[0]
        if len(idx):
            out = np.empty((len(idx), rows.shape[1]))
            reference_at(t_s[idx], seg, out)
            rows[idx] = out
            done[idx] = True
    if not done.all():  # the segments cover [0, duration]: never hand back uninitialised rows
        raise DlccError(f"no reference segment holds t = {t_s[~done][0]!r} s (path of {problem.duration_s} s)")
    return rows


@dataclass(frozen=True)
class _Plan:
    """One MuJoCo run, prepared: the model, the law or the open-loop torques, the reference at the control instants."""

    problem: Problem
    arm: ArmModel
    marm: MujocoArm
    settings: MujocoSettings
    control: str
    law: ControlLaw | None  # the case's controller (closed loop only)
    drive: tuple | None
    payload_kg: float
    controller_payload_kg: float
    substeps: int
    every: int
    t_ctrl: np.ndarray  # (n_ctrl + 1,) control instants
    ref: np.ndarray  # (n_ctrl + 1, 6 + 3 N) reference at the control instants
    mid_ref: np.ndarray  # (n_ctrl + 1, 6 + 3 N) reference in the middle of each period
    held: np.ndarray | None  # (n_ctrl + 1, N) joint ctrl over each period: torque replay's torque, a drive's set-point
    replay_at: np.ndarray | None  # (n_ctrl + 1, N) torque reported at each instant (torque replay)
    note: str
    failure: str  # why the run must end at its last control instant although it completed ('' if it need not)
    tip_columns: np.ndarray  # (N,) column of each link's tip deflection in q
    tip_limits_m: np.ndarray  # (N,) divergence threshold of each link's tip deflection [m]

    @property
    def n_ctrl(self) -> int:
        return len(self.t_ctrl) - 1

    @property
    def period(self) -> float:
        return self.settings.control_period_s

    @property
    def is_sequence(self) -> bool:
        """True when the whole control sequence is known in advance (a rollout runs it)."""
        return self.control != "closed_loop" or self.drive is not None


@dataclass
class _Trace:
    """What an executor recorded at the control instants 0..reached (inclusive)."""

    q: np.ndarray  # (n_ctrl + 1, n_q) analytic coordinates
    qd: np.ndarray
    tau: np.ndarray  # (n_ctrl + 1, N) torque reported at each instant
    tip: np.ndarray  # (n_ctrl + 1, 2) end-effector position (at the output instants)
    base_force: np.ndarray  # (n_ctrl + 1, 2) force the base exerts over the period that starts there
    reached: int = 0
    status: RunStatus = RunStatus.COMPLETED
    message: str = ""


def simulate_mujoco(
    problem: Problem,
    payload_kg: float,
    settings: MujocoSettings | None = None,
    control: str = "closed_loop",
    torque_source: SimulationResult | None = None,
    controller_payload_kg: float | None = None,
    duration_s: float | None = None,
    marm: MujocoArm | None = None,
) -> SimulationResult:
    """Simulate the MuJoCo arm carrying ``payload_kg`` along the case's path.

    Parameters
    ----------
    problem : Problem
        The analytic problem: reference, motors and the controller's model (its element count).
    payload_kg : float
    settings : MujocoSettings, optional
        Default: :func:`mujoco_sim.settings_for` of the case.
    control : str
        ``"closed_loop"``, ``"torque_replay"`` (then ``torque_source`` is required) or ``"joint_servo"``.
    torque_source : SimulationResult, optional
        Run whose ``torque_nm`` history is replayed.
    controller_payload_kg : float, optional
        Payload the controller's model assumes (default: the true payload).
    duration_s : float, optional
        Stop earlier than the path's end (tests, quick checks).
    marm : MujocoArm, optional
        A compiled arm to reuse (must carry ``payload_kg``).

    Returns
    -------
    SimulationResult
        On the problem's output grid (its step must be a multiple of the control period), in the
        analytic coordinates; ``engine`` is ``"mujoco"`` and ``extras`` holds
        ``base_tracking_error_m`` (peak), ``joint_tracking_error_rad`` (peak, servo mode), ``steps``,
        ``control_period_s``, ``timestep_s``, ``segments_per_link``, ``link_model``, ``integrator`` and
        ``wall_time_per_sim_s``.
    """
    start = time.perf_counter()
    plan = _plan(problem, payload_kg, settings, control, torque_source, controller_payload_kg, duration_s, marm)
    trace = _traces_of_rollouts([plan])[0] if plan.is_sequence else _step_loop(plan)
    return _result(plan, trace, time.perf_counter() - start)


def simulate_mujoco_batch(problem: Problem, payloads_kg: list[float], settings: MujocoSettings | None = None,
                          control: str = "joint_servo", torque_sources: list[SimulationResult] | None = None,
                          threads: int | None = None) -> list[SimulationResult]:
    """MuJoCo runs at several payloads in one rollout, in parallel: open loop, or a drive law in closed loop.

    ``control`` is ``joint_servo``, ``torque_replay`` or ``closed_loop`` under a feed-forward + joint
    PD controller (its controller told each run's payload). One model per payload (all of the same
    size) and one thread per core (``threads``, default ``os.cpu_count()``); results as
    :func:`simulate_mujoco` gives them, in the order of ``payloads_kg``.
    """
    import os

    start = time.perf_counter()
    sources = torque_sources or [None] * len(payloads_kg)
    plans = [_plan(problem, m, settings, control, src, None, None, None) for m, src in zip(payloads_kg, sources)]
    if not all(p.is_sequence for p in plans):
        raise DlccError(f"the case's controller {problem.case.control.type!r} needs the measured state at every "
                        "control period: run it with simulate_mujoco, one payload at a time")
    traces = _traces_of_rollouts(plans, threads or os.cpu_count() or 1)
    wall = (time.perf_counter() - start) / max(len(plans), 1)
    return [_result(p, t, wall) for p, t in zip(plans, traces)]


def _plan(problem: Problem, payload_kg: float, settings: MujocoSettings | None, control: str,
          torque_source: SimulationResult | None, controller_payload_kg: float | None, duration_s: float | None,
          marm: MujocoArm | None) -> _Plan:
    from mujoco_sim import settings_for

    if control not in CONTROLS:
        raise DlccError(f"control must be one of {CONTROLS}, got {control!r}")
    if control == "torque_replay" and torque_source is None:
        raise DlccError("control='torque_replay' needs torque_source, the run whose torques are replayed")
    settings = settings or settings_for(problem.case)
    arm = problem.arm_with_payload(payload_kg)
    ctrl_kg = payload_kg if controller_payload_kg is None else float(controller_payload_kg)
    # only the closed loop runs the case's controller (the open-loop modes never build it)
    law = control_law(problem, arm, ctrl_kg) if control == "closed_loop" else None
    drive = drive_gains(law) if law is not None else None
    servo = JOINT_SERVO if control == "joint_servo" else None
    if marm is None:
        marm = build_mujoco_arm(problem.case, arm, payload_kg, settings, joint_servo=servo or drive)
    period = settings.control_period_s
    substeps = int(round(period / settings.timestep_s))
    every = problem.case.simulation.output_step_s / period
    if abs(every - round(every)) > 1e-9 or round(every) < 1:
        raise DlccError(f"simulation.output_step_s = {problem.case.simulation.output_step_s} s must be a "
                        f"multiple of the MuJoCo control period {period} s")
    end = problem.duration_s if duration_s is None else min(duration_s, problem.duration_s)
    note = failure = ""
    if law is not None and law.ff_end_s < end:  # the feed-forward model did not complete the path: nor can the run
        end, failure = law.ff_end_s, feedforward_failure(law, problem)
    if control == "torque_replay" and torque_source.t_s[-1] < end - 1e-12:
        end = float(torque_source.t_s[-1])  # never hold a failed run's last torque: stop where it stopped
        note = f"the replayed run ends at t = {end:.4g} s ({torque_source.status})"
    n_ctrl = int(np.floor(end / period + 1e-9))
    if n_ctrl < 1:
        raise DlccError(f"the MuJoCo run would last {end:.4g} s, less than one control period ({period:g} s)"
                        + (f": {note}" if note else ""))
    t_ctrl = np.arange(n_ctrl + 1) * period
    t_mid = np.minimum(t_ctrl + 0.5 * period, problem.duration_s)
    mid_ref = interpolated_reference_rows(problem, t_mid)
    held = replay_at = None
    if control == "torque_replay":
        src_t, src_tau = torque_source.t_s, torque_source.torque_nm
        # applied: the source torque at the middle of each hold interval; reported: at the sample time
        mid = np.minimum(t_ctrl + 0.5 * period, src_t[-1])
        held = np.stack([np.interp(mid, src_t, src_tau[:, j]) for j in range(arm.n_links)], axis=1)
        replay_at = np.stack([np.interp(t_ctrl, src_t, src_tau[:, j]) for j in range(arm.n_links)], axis=1)
    elif drive is not None:
        held = _drive_setpoints(arm, law, t_mid, mid_ref)
    return _Plan(problem, arm, marm, settings, control, law, drive, float(payload_kg), ctrl_kg, substeps,
                 int(round(every)), t_ctrl, interpolated_reference_rows(problem, t_ctrl), mid_ref, held, replay_at,
                 note, failure, np.array([arm.link_flex_slice(i).stop - 2 for i in range(arm.n_links)]),
                 problem.case.simulation.divergence_deflection_fraction * np.array([lk.length_m for lk in arm.links]))


def _drive_setpoints(arm: ArmModel, law: ControlLaw, t_s: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Set-point τ_ff + K_p θ_d + K_d θ̇_d of a drive law at instants ``t_s`` with reference rows ``ref``, shape (k, N).

    The drive adds −K_p θ − K_d θ̇ on its own encoder (:func:`dlcc.controllers.drive_gains`), so the
    torque it applies is the law's. τ_ff is the law on the reference itself, where its PD is zero.
    """
    nj, th = arm.n_links, arm.theta_index
    q, qd = np.zeros((len(t_s), arm.n_q)), np.zeros((len(t_s), arm.n_q))
    q[:, th], qd[:, th] = ref[:, 6:6 + nj], ref[:, 6 + nj:6 + 2 * nj]
    out = np.empty((len(t_s), nj))
    control_torques(law, np.ascontiguousarray(t_s, dtype=float), np.ascontiguousarray(ref), q, qd, arm.arrays, out)
    return out + law.kp * q[:, th] + law.kd * qd[:, th]


def _initial_state(plan: _Plan, d: mujoco.MjData) -> None:
    """Joints on the reference, links straight and at rest, base on its path."""
    marm, ref, nj = plan.marm, plan.ref, plan.arm.n_links
    d.qpos[marm.base_qpos] = ref[0, 0:2]
    d.qvel[marm.base_dof] = ref[0, 2:4]
    for i, la in enumerate(marm.links):
        d.qpos[la.hinge_qpos] = ref[0, 6 + i]
        d.qvel[la.hinge_dof] = ref[0, 6 + nj + i]
    mujoco.mj_forward(plan.marm.model, d)


def _base_command(plan: _Plan, rows: np.ndarray, position_rows: np.ndarray | None = None) -> np.ndarray:
    """Base actuator ctrl M (ẍ_ref + 2 ω ẋ_ref + ω² x_ref) for reference rows, shape (k, 2).

    ``position_rows`` (default ``rows``) give x_ref when the drive's position feedback acts at other
    instants than its rate feedback (``implicitfast``, see :func:`_open_loop_controls`).
    """
    w = BASE_DRIVE_OMEGA
    x_ref = (rows if position_rows is None else position_rows)[:, 0:2]
    return plan.marm.base_drive_mass_kg * (rows[:, 4:6] + 2 * w * rows[:, 2:4] + w * w * x_ref)


def _arm_momentum(plan: _Plan, d: mujoco.MjData) -> np.ndarray:
    """Linear momentum [kg·m/s] in the plane of everything the base carries, base body included, shape (2,).

    Over a control period the force the base exerts (the analytic model's base force: what keeps the
    base on its path) is this momentum's change divided by the period, whatever the drive does inside
    the period; the armature of the slides is a modelling device and is not part of it.
    """
    m = plan.marm.model
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_comVel(m, d)
    mujoco.mj_subtreeVel(m, d)
    base = plan.marm.base_body
    return m.body_subtreemass[base] * d.subtree_linvel[base][:2]


def _new_trace(plan: _Plan) -> _Trace:
    k, n, nj = plan.n_ctrl + 1, plan.arm.n_q, plan.arm.n_links
    return _Trace(np.zeros((k, n)), np.zeros((k, n)), np.zeros((k, nj)), np.zeros((k, 2)), np.zeros((k, 2)))


def _first_deflection_failure(plan: _Plan, q: np.ndarray, first_index: int = 0) -> tuple[int | None, str]:
    """First row j of ``q`` (shape (k, n_q), control instants ``first_index`` + 0..k-1) with a link tip beyond the
    divergence threshold (or not finite), and its message; ``(None, '')`` if there is none."""
    tips = q[:, plan.tip_columns]
    within = np.abs(tips) <= plan.tip_limits_m  # False for NaN
    if within.all():
        return None, ""
    j = int(np.argmin(within.all(axis=1)))
    i = int(np.argmin(within[j]))
    return j, (f"the MuJoCo arm diverged at t = {plan.t_ctrl[first_index + j]:.4g} s: link {i + 1} tip deflection "
               f"{tips[j, i]:.4g} m exceeds {plan.tip_limits_m[i]:.4g} m")


def _step_loop(plan: _Plan) -> _Trace:
    """The closed loop: map the state, evaluate the law, hold it for one control period (module docstring).

    Only what the law needs happens between the steps; the base force and the tip position come from the
    recorded states afterwards (:func:`_record_kinematics`), as for a rollout.
    """
    m, marm, arm, law = plan.marm.model, plan.marm, plan.arm, plan.law
    d = mujoco.MjData(m)
    _initial_state(plan, d)
    tr = _new_trace(plan)
    model = arm.arrays  # the controller's model; its payload is law.payload
    base_cmd = _base_command(plan, plan.mid_ref)
    q, qd = tr.q, tr.qd
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    snapshot = np.empty((plan.n_ctrl + 1, mujoco.mj_stateSize(m, spec)))
    recorded = 0
    for j in range(plan.n_ctrl + 1):
        mujoco.mj_getState(m, d, snapshot[j], spec)
        recorded = j + 1
        analytic_state(marm, arm, d.qpos, d.qvel, q[j], qd[j])
        if not (np.abs(q[j, plan.tip_columns]) <= plan.tip_limits_m).all():  # diverged (or not finite)
            tr.status, tr.message = RunStatus.DIVERGED, _first_deflection_failure(plan, q[j:j + 1], j)[1]
            break
        tau = control_torque(law, plan.t_ctrl[j], plan.ref[j], q[j], qd[j], model)
        if not np.all(np.isfinite(tau)):
            tr.status = RunStatus.DIVERGED
            tr.message = (f"the MuJoCo run diverged at t = {plan.t_ctrl[j]:.4g} s: the joint torque is not finite "
                          f"({tau})")
            break
        tr.tau[j] = tau
        tr.reached = j
        if j == plan.n_ctrl:
            break
        d.ctrl[marm.base_actuators] = base_cmd[j]
        d.ctrl[marm.joint_actuators] = tau
        mujoco.mj_step(m, d, plan.substeps)
        bad = _bad_state_warning(d)
        if bad:
            tr.status = RunStatus.DIVERGED
            tr.message = (f"the MuJoCo simulation diverged between t = {plan.t_ctrl[j]:.4g} and "
                          f"{plan.t_ctrl[j + 1]:.4g} s: {bad}")
            break
    _record_kinematics(plan, snapshot[:recorded], tr)
    return tr


def _record_kinematics(plan: _Plan, snapshot: np.ndarray, tr: _Trace) -> None:
    """Base force over each period and end-effector position at the output instants, from the full physics states
    ``snapshot`` at control instants 0, 1, … (shape (k, state size))."""
    m = plan.marm.model
    d = mujoco.MjData(m)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    momentum = None
    for j, state in enumerate(snapshot):
        mujoco.mj_setState(m, d, state, spec)
        previous, momentum = momentum, _arm_momentum(plan, d)  # also leaves the kinematics of this state
        if previous is not None:
            tr.base_force[j - 1] = (momentum - previous) / plan.period
        if j % plan.every == 0:
            tr.tip[j] = d.site_xpos[plan.marm.end_effector_site][:2]


def _open_loop_controls(plan: _Plan) -> np.ndarray:
    """Actuator controls of every step of an open-loop run, shape (n_ctrl · substeps, nu)."""
    marm, nj = plan.marm, plan.arm.n_links
    n_steps = plan.n_ctrl * plan.substeps
    t_end = (np.arange(n_steps) + 1) * plan.settings.timestep_s
    # rate set-points at the end of each step (both integrators are implicit in velocity); position set-points
    # there too under `discrete` (implicit in position), at the start of the step under `implicitfast`
    rates = interpolated_reference_rows(plan.problem, np.minimum(t_end, plan.problem.duration_s))
    positions = rates if plan.settings.integrator == "discrete" else np.vstack([plan.ref[:1], rates[:-1]])
    ctrl = np.zeros((n_steps, marm.model.nu))
    ctrl[:, marm.base_actuators] = _base_command(plan, rates, positions)
    if plan.control == "joint_servo":
        kp, kv = JOINT_SERVO
        ctrl[:, marm.joint_actuators] = kp * positions[:, 6:6 + nj] + kv * rates[:, 6 + nj:6 + 2 * nj]
    else:  # torque replay, or a drive law's set-points (held over each control period)
        ctrl[:, marm.joint_actuators] = np.repeat(plan.held[:-1], plan.substeps, axis=0)
    return ctrl


def _traces_of_rollouts(plans: list[_Plan], threads: int = 1) -> list[_Trace]:
    """Run the open-loop plans in one :func:`mujoco.rollout.rollout` call and map their states."""
    from mujoco import rollout

    models = [p.marm.model for p in plans]
    datas = [mujoco.MjData(models[0]) for _ in range(max(1, min(threads, len(plans))))]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    n_steps = max(p.n_ctrl * p.substeps for p in plans)
    initial, controls = [], []
    for p in plans:
        d = mujoco.MjData(p.marm.model)
        _initial_state(p, d)
        state = np.empty(mujoco.mj_stateSize(p.marm.model, spec))
        mujoco.mj_getState(p.marm.model, d, state, spec)
        initial.append(state)
        c = _open_loop_controls(p)
        controls.append(np.vstack([c, np.repeat(c[-1:], n_steps - len(c), axis=0)]) if len(c) < n_steps else c)
    states, _ = rollout.rollout(models if len(models) > 1 else models[0], datas if len(datas) > 1 else datas[0],
                                np.array(initial), np.array(controls))
    return [_trace_of_states(p, initial[i], states[i]) for i, p in enumerate(plans)]


def _trace_of_states(plan: _Plan, initial: np.ndarray, states: np.ndarray) -> _Trace:
    """Map a rollout's states at the control instants to the analytic coordinates, as :func:`_step_loop` records.

    ``initial`` is the full physics state at t = 0 and ``states[k]`` the one after step k + 1.
    """
    m, marm, arm = plan.marm.model, plan.marm, plan.arm
    n_steps = plan.n_ctrl * plan.substeps
    # A step that MuJoCo rejects (non-finite or huge state or control) ends the rollout: its last state is copied
    # into the remaining rows and the time stops, and its warning counters are not kept. Cut there.
    h = plan.settings.timestep_s
    times = np.concatenate([initial[:1], states[:n_steps, 0]])
    good = np.concatenate([[True], np.abs(np.diff(times) - h) <= 1e-6 * h])
    good[1:] &= np.all(np.isfinite(states[:n_steps, 1:1 + m.nq + m.nv]), axis=1)
    valid = len(good) if good.all() else int(np.argmin(good))  # the states after 0..valid-1 steps are sound

    def after(steps: np.ndarray) -> np.ndarray:  # the states after `steps` steps, shape (len(steps), state size)
        return np.where((steps == 0)[:, None], initial[None, :], states[np.maximum(steps - 1, 0)])

    tr = _new_trace(plan)
    rows = np.arange(plan.n_ctrl + 1) * plan.substeps
    n_ok = int(np.searchsorted(rows, valid))  # control instants whose state is sound
    snapshot = after(rows[:n_ok])
    analytic_state(marm, arm, snapshot[:, 1:1 + m.nq], snapshot[:, 1 + m.nq:1 + m.nq + m.nv], tr.q[:n_ok],
                   tr.qd[:n_ok])
    failed, failure = _first_deflection_failure(plan, tr.q[:n_ok])
    if failed is not None:
        n_ok = failed
        tr.status, tr.message = RunStatus.DIVERGED, failure
    elif n_ok <= plan.n_ctrl:
        tr.status = RunStatus.DIVERGED
        tr.message = (f"MuJoCo stopped the run between t = {plan.t_ctrl[n_ok - 1]:.4g} and "
                      f"{plan.t_ctrl[n_ok]:.4g} s: a non-finite or huge state or control")
    tr.reached = max(n_ok - 1, 0)
    ok, nj, th = slice(0, n_ok), arm.n_links, arm.theta_index
    if plan.control == "joint_servo":
        # the servo torque of the step that ends at each instant: θ̇ at its end under both integrators, θ at its end
        # under `discrete` (implicit in position) but at its start under `implicitfast` (explicit in position),
        # each against the set-points of _open_loop_controls
        kp, kv = JOINT_SERVO
        if plan.settings.integrator == "discrete":
            position_error = plan.ref[ok, 6:6 + nj] - tr.q[ok][:, th]
        else:
            hinges = 1 + np.array([la.hinge_qpos for la in marm.links])
            before = after(np.maximum(rows[ok] - 1, 0))[:, hinges]
            t_before = np.maximum(plan.t_ctrl[ok] - h, 0.0)
            position_error = interpolated_reference_rows(plan.problem, t_before)[:, 6:6 + nj] - before
        tr.tau[ok] = kp * position_error + kv * (plan.ref[ok, 6 + nj:6 + 2 * nj] - tr.qd[ok][:, th])
    elif plan.control == "closed_loop":  # the drive law at each instant on its state
        control_torques(plan.law, plan.t_ctrl[:n_ok], plan.ref[:n_ok], tr.q[:n_ok], tr.qd[:n_ok], arm.arrays,
                        tr.tau[:n_ok])
    else:
        tr.tau[ok] = plan.replay_at[ok]
    _record_kinematics(plan, snapshot[:n_ok], tr)
    return tr


def _result(plan: _Plan, tr: _Trace, wall: float) -> SimulationResult:
    """The run on the output grid (every ``plan.every``-th control instant up to the last one reached)."""
    problem, arm, every = plan.problem, plan.arm, plan.every
    last = tr.reached
    rows = np.arange(0, last + 1, every)
    k_out = len(rows)
    force = tr.base_force[rows].copy()
    if last - rows[-1] < 1 and k_out > 1:  # no complete interval followed the last sample: keep the previous force
        force[-1] = force[-2]
    t_out = np.arange(k_out) * plan.period * every
    on_grid = len(problem.t_s) >= k_out and np.allclose(problem.t_s[:k_out], t_out, atol=1e-9)
    desired = (problem.desired_tip_m[:k_out].copy() if on_grid else
               np.stack([np.interp(t_out, problem.t_s, problem.desired_tip_m[:, c]) for c in range(2)], axis=1))
    qd_k = tr.qd[rows]
    qdd_k = np.gradient(qd_k, t_out, axis=0) if k_out > 2 else np.zeros_like(qd_k)
    rate = qd_k[:, arm.theta_index]
    k1, k2 = problem.stall_torque_nm, problem.speed_coefficient_nm_s_rad
    ref = plan.ref[: last + 1]
    base_err = float(np.hypot(*(tr.q[: last + 1, 0:2] - ref[:, 0:2]).T).max())
    nj = arm.n_links
    joint_err = (float(np.abs(tr.q[: last + 1][:, arm.theta_index] - ref[:, 6:6 + nj]).max())
                 if plan.control == "joint_servo" else 0.0)
    simulated = float(plan.t_ctrl[last])
    steps = int(last * plan.substeps)
    status = tr.status
    if status == RunStatus.COMPLETED and plan.failure:
        status, tr.message = RunStatus.DIVERGED, plan.failure
    message = f"{tr.message}; {plan.note}" if tr.message and plan.note else (tr.message or plan.note)
    s = plan.settings
    return SimulationResult(
        status=status, message=message, payload_kg=plan.payload_kg,
        controller_payload_kg=plan.controller_payload_kg, t_s=t_out, q=tr.q[rows], qd=qd_k, qdd=qdd_k,
        torque_nm=tr.tau[rows], upper_bound_nm=k1 - k2 * rate, lower_bound_nm=-k1 - k2 * rate, tip_m=tr.tip[rows],
        desired_tip_m=desired, base_force_n=force, desired_theta_rad=plan.ref[rows, 6:6 + nj].copy(),
        wall_time_s=wall, n_rhs=steps, control=TorqueSource(f"mujoco_{plan.control}"),
        engine="mujoco",
        extras={"base_tracking_error_m": base_err, "joint_tracking_error_rad": joint_err, "steps": steps,
                "control_period_s": plan.period, "timestep_s": s.timestep_s, "segments_per_link": s.segments_per_link,
                "link_model": s.link_model,
                "integrator": s.integrator, "wall_time_per_sim_s": wall / simulated if simulated > 0 else None})


#: MuJoCo warnings that mean the state was reset or a control was dropped: the run is no longer valid.
_BAD_WARNINGS = {
    mujoco.mjtWarning.mjWARN_BADQPOS: "non-finite or huge position (MuJoCo reset the state)",
    mujoco.mjtWarning.mjWARN_BADQVEL: "non-finite or huge velocity (MuJoCo reset the state)",
    mujoco.mjtWarning.mjWARN_BADQACC: "non-finite or huge acceleration (MuJoCo reset the state)",
    mujoco.mjtWarning.mjWARN_BADCTRL: "non-finite or huge control (MuJoCo zeroed it)",
}


def _bad_state_warning(d: mujoco.MjData) -> str:
    """Why the last steps are invalid ('' if they are fine), from MuJoCo's warning counters."""
    return "; ".join(text for w, text in _BAD_WARNINGS.items() if d.warning[w].number > 0)
