"""Drive the MuJoCo arm along the case's path with the analytic controller, or replay torques.

Control loop (zero-order hold, period ``control_period_s``, ``timestep_s`` MuJoCo steps inside)
---------------------------------------------------------------------------------------------
At every control instant t_c the MuJoCo state is mapped to the analytic coordinates
(:func:`mujoco_sim.model.analytic_state`) and

* **closed loop**: the joint torques are the case's controller (:mod:`dlcc.controllers`: the paper's
  feedback linearization of eqs. 9–10 by default) evaluated by the same compiled code as the
  analytic simulation (:func:`dlcc.control.control_torque`), with the analytic model (the
  controller's model, carrying the controller's payload) at the measured state and the reference
  θ_d, θ̇_d, θ̈_d, ẍ_b at t_c;
* **torque replay**: the torques of an analytic run, linearly interpolated at the middle of the
  hold interval, are applied open loop (this separates model differences from control effects);
* **joint servo**: stiff joint servos (:data:`JOINT_SERVO`, integrated implicitly by MuJoCo) make
  the joints follow θ_d(t), updated at every MuJoCo step. This is what eq. 9 achieves exactly on
  its own model (θ̈ = ν with θ(0) = θ_d(0) gives θ ≡ θ_d): the *ideal* closed loop, with the torque
  it needs measured from the actuators, independent of the analytic model.

Base drive
----------
MuJoCo cannot prescribe a joint's motion. The base slides carry a large armature (default
10⁴ kg, ~4000× the arm) and a force f = M_eff (ẍ_ref + 2 ω (ẋ_ref − ẋ) + ω² (x_ref − x)) with
ω = 2π·50 rad/s, so the arm's reaction moves the base by ~reaction / (M_eff ω²), micrometres;
the tracking error is measured and reported. The force the base itself must exert (the
analytic model's base force) is the applied force minus armature × base acceleration.

A run whose rod tip deflects by more than ``divergence_deflection_fraction`` of its length or
whose state stops being finite is stopped with status ``"diverged"``, with time and link.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from dlcc.control import control_torque
from dlcc.controllers import control_law, drive_gains
from dlcc.problem import Problem, sample_reference
from dlcc.simulate import SimulationResult
from fem_model.errors import DlccError
from mujoco_sim.mjcf import MujocoSettings
from mujoco_sim.model import MujocoArm, analytic_state, build_mujoco_arm, tip_deflection_rates

#: Natural frequency of the base drive's tracking loop [rad/s].
BASE_DRIVE_OMEGA = 2 * np.pi * 50.0

#: Stiffness and damping of the joint servos of ``control="joint_servo"`` [N·m/rad, N·m·s/rad]: a 50 N·m
#: torque then costs 5e-6 rad of tracking error (~0.01 mm at the tip of case 1).
JOINT_SERVO = (1e7, 1e4)

CONTROLS = ("closed_loop", "torque_replay", "joint_servo")


def _reference_rows(problem: Problem, t_s: np.ndarray) -> np.ndarray:
    """t_ref rows [x, y, ẋ, ẏ, ẍ, ÿ, θ_d, θ̇_d, θ̈_d] at ``t_s``, shape (k, 6 + 3 N)."""
    value, rate, acc = sample_reference(problem.base_path, problem.reference, t_s)
    return np.concatenate([value[:, :2], rate[:, :2], acc[:, :2], value[:, 2:], rate[:, 2:], acc[:, 2:]],
                          axis=1)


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
        ``control_period_s``, ``timestep_s``, ``segments_per_link`` and ``wall_time_per_sim_s``.
    """
    from mujoco_sim import settings_for

    start = time.perf_counter()
    if control not in CONTROLS:
        raise DlccError(f"control must be one of {CONTROLS}, got {control!r}")
    if control == "torque_replay" and torque_source is None:
        raise DlccError("control='torque_replay' needs torque_source, the run whose torques are replayed")
    settings = settings or settings_for(problem.case)
    arm = problem.arm_with_payload(payload_kg)
    ctrl_kg = payload_kg if controller_payload_kg is None else float(controller_payload_kg)
    law = control_law(problem, arm, ctrl_kg)
    drive = drive_gains(law) if control == "closed_loop" else None
    servo = JOINT_SERVO if control == "joint_servo" else None
    if marm is None:
        marm = build_mujoco_arm(problem.case, arm, payload_kg, settings, joint_servo=servo or drive)
    m = marm.model
    d = mujoco.MjData(m)
    model_arrays = arm.packed[:-1]  # the controller's model; its payload is law.payload
    fl_all = arm.flexural_index.astype(np.int64)

    period = settings.control_period_s
    substeps = int(round(period / settings.timestep_s))
    every = problem.case.simulation.output_step_s / period
    if abs(every - round(every)) > 1e-9 or round(every) < 1:
        raise DlccError(f"simulation.output_step_s = {problem.case.simulation.output_step_s} s must be a "
                        f"multiple of the MuJoCo control period {period} s")
    every = int(round(every))
    end = problem.duration_s if duration_s is None else min(duration_s, problem.duration_s)
    replay_note = ""
    if control == "torque_replay" and torque_source.t_s[-1] < end - 1e-12:
        end = float(torque_source.t_s[-1])  # never hold a failed run's last torque: stop where it stopped
        replay_note = f"the replayed run ends at t = {end:.4g} s ({torque_source.status})"
    n_ctrl = int(np.floor(end / period + 1e-9))
    t_ctrl = np.arange(n_ctrl + 1) * period
    ref = _reference_rows(problem, t_ctrl)
    if drive is not None:  # the drive's set-point change from t_c to the middle of each hold interval
        nj = arm.n_links
        mid_ref = _reference_rows(problem, np.minimum(t_ctrl + 0.5 * period, problem.duration_s))
        drive_shift = (drive[0] * (mid_ref[:, 6:6 + nj] - ref[:, 6:6 + nj])
                       + drive[1] * (mid_ref[:, 6 + nj:6 + 2 * nj] - ref[:, 6 + nj:6 + 2 * nj]))
    if servo is not None:  # θ_d, θ̇_d at the end of every MuJoCo step inside each hold interval
        t_fine = (np.arange(n_ctrl)[:, None] * substeps + np.arange(1, substeps + 1)[None, :]) * settings.timestep_s
        fine = _reference_rows(problem, np.minimum(t_fine.ravel(), problem.duration_s))
        nj = arm.n_links
        servo_ctrl = (servo[0] * fine[:, 6:6 + nj] + servo[1] * fine[:, 6 + nj:6 + 2 * nj]).reshape(
            n_ctrl, substeps, nj)
    if control == "torque_replay":
        src_t, src_tau = torque_source.t_s, torque_source.torque_nm
        # applied: the source torque at the middle of each hold interval; reported: at the sample time
        mid = np.minimum(t_ctrl + 0.5 * period, src_t[-1])
        replay = np.stack([np.interp(mid, src_t, src_tau[:, j]) for j in range(arm.n_links)], axis=1)
        replay_at = np.stack([np.interp(t_ctrl, src_t, src_tau[:, j]) for j in range(arm.n_links)], axis=1)

    n_out = n_ctrl // every + 1
    n = arm.n_q
    q_out, qd_out = np.zeros((n_out, n)), np.zeros((n_out, n))
    tau_out, tip_out, force_out = np.zeros((n_out, arm.n_links)), np.zeros((n_out, 2)), np.zeros((n_out, 2))
    q, qd = np.zeros(n), np.zeros(n)

    # initial state: joints on the reference, links straight and at rest, base on its path
    d.qpos[marm.base_qpos] = ref[0, 0:2]
    d.qvel[marm.base_dof] = ref[0, 2:4]
    for i, la in enumerate(marm.links):
        d.qpos[la.hinge_qpos] = ref[0, 6 + i]
        d.qvel[la.hinge_dof] = ref[0, 6 + arm.n_links + i]
    mujoco.mj_forward(m, d)

    limits = problem.case.simulation.divergence_deflection_fraction * np.array([s.length_m for s in arm.links])
    tip_rows = [arm.link_flex_slice(i).stop - 2 for i in range(arm.n_links)]
    armature = settings.base_armature_kg
    w = BASE_DRIVE_OMEGA
    status, message, k_out, track_err, joint_err = "completed", "", 0, 0.0, 0.0
    pending = -1  # output row whose base force waits for the acceleration of the coming interval
    j = 0
    for j in range(n_ctrl + 1):
        analytic_state(marm, arm, d.qpos, d.qvel, q, qd)
        defl = np.abs(q[tip_rows]) / limits
        if defl.max() > 1.0:
            i = int(np.argmax(defl))
            status = "diverged"
            message = (f"the MuJoCo arm diverged at t = {t_ctrl[j]:.4g} s: link {i + 1} tip deflection "
                       f"{q[tip_rows[i]]:.4g} m exceeds {limits[i]:.4g} m")
            break
        r = ref[j]
        if control == "closed_loop":
            if drive is not None:  # laws that read a tip sensor get the tip body's own rate
                qd[law.tip_index] = tip_deflection_rates(marm, d.qpos, d.qvel)
            tau = control_torque(law, r, q, qd, *model_arrays, fl_all)
            reported = tau
            if drive is not None:  # the drive subtracts K_p θ + K_d θ̇ at every step (see drive_gains)
                th = arm.theta_index
                command = tau + drive[0] * q[th] + drive[1] * qd[th] + drive_shift[j]
        elif control == "torque_replay":
            tau, reported = replay[j], replay_at[j]
        else:
            # the discrete integrator applies the servo force at the end of each step, i.e. at this state
            nj, th = arm.n_links, arm.theta_index
            tau = servo[0] * (r[6:6 + nj] - q[th]) + servo[1] * (r[6 + nj:6 + 2 * nj] - qd[th])
            reported = tau
            joint_err = max(joint_err, float(np.abs(q[th] - r[6:6 + nj]).max()))
        if not np.all(np.isfinite(tau)):
            status = "diverged"
            message = f"the MuJoCo run diverged at t = {t_ctrl[j]:.4g} s: the joint torque is not finite ({tau})"
            break
        # base drive (see the module docstring)
        xb, vb = d.qpos[marm.base_qpos].copy(), d.qvel[marm.base_dof].copy()
        track_err = max(track_err, float(np.hypot(*(xb - r[0:2]))))
        f_base = marm.base_effective_mass_kg * (r[4:6] + 2 * w * (r[2:4] - vb) + w * w * (r[0:2] - xb))
        if j % every == 0:
            k = j // every
            q_out[k], qd_out[k], tau_out[k] = q, qd, reported  # the state mapped above (copied into the rows)
            tip_out[k] = d.site_xpos[marm.end_effector_site][:2]
            pending = k
            k_out = k + 1
        if j == n_ctrl:
            break
        d.ctrl[marm.base_actuators] = f_base
        if servo is None:
            d.ctrl[marm.joint_actuators] = tau if drive is None else command
            mujoco.mj_step(m, d, substeps)
        else:
            for s in range(substeps):
                d.ctrl[marm.joint_actuators] = servo_ctrl[j, s]
                mujoco.mj_step(m, d)
        bad = _bad_state_warning(d)
        if bad:
            status = "diverged"
            message = f"the MuJoCo simulation diverged between t = {t_ctrl[j]:.4g} and {t_ctrl[j + 1]:.4g} s: {bad}"
            break
        if pending >= 0:  # force the base itself exerts over this interval: applied − armature × mean acceleration
            force_out[pending] = f_base - armature * (d.qvel[marm.base_dof] - vb) / period
            pending = -1

    if pending > 0:  # no complete interval followed the last sample (end or failure): keep the previous force
        force_out[pending] = force_out[pending - 1]
    t_out = np.arange(k_out) * period * every
    on_grid = len(problem.t_s) >= k_out and np.allclose(problem.t_s[:k_out], t_out, atol=1e-9)
    desired = (problem.desired_tip_m[:k_out].copy() if on_grid else
               np.stack([np.interp(t_out, problem.t_s, problem.desired_tip_m[:, c]) for c in range(2)], axis=1))
    qd_k = qd_out[:k_out]
    qdd_k = np.gradient(qd_k, t_out, axis=0) if k_out > 2 else np.zeros_like(qd_k)
    rate = qd_k[:, arm.theta_index]
    k1, k2 = problem.stall_torque_nm, problem.speed_coefficient_nm_s_rad
    wall = time.perf_counter() - start
    simulated = float(t_ctrl[min(j, n_ctrl)])
    if replay_note:
        message = f"{message}; {replay_note}" if message else replay_note
    return SimulationResult(
        status=status, message=message, payload_kg=float(payload_kg), controller_payload_kg=ctrl_kg,
        t_s=t_out, q=q_out[:k_out], qd=qd_k, qdd=qdd_k, torque_nm=tau_out[:k_out],
        upper_bound_nm=k1 - k2 * rate, lower_bound_nm=-k1 - k2 * rate, tip_m=tip_out[:k_out],
        desired_tip_m=desired, base_force_n=force_out[:k_out], wall_time_s=wall, n_rhs=int(j * substeps),
        control=f"mujoco_{control}", engine="mujoco",
        extras={"base_tracking_error_m": track_err, "joint_tracking_error_rad": joint_err,
                "steps": int(j * substeps), "control_period_s": period,
                "timestep_s": settings.timestep_s, "segments_per_link": settings.segments_per_link,
                "wall_time_per_sim_s": wall / simulated if simulated > 0 else None})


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
