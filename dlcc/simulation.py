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

from dlcc.columns import row_max, rows_all
from dlcc.control import MODES
from dlcc.controllers import (
    ControlLaw,
    control_law,
    feedback_linearization,
    feedforward_failure,
    own_model_run,
)
from dlcc.controllers.law import JOINT_PD, without_table
from dlcc.errors import DlccError, IntegrationError
from dlcc.exponential import DIRECTION_STEP_S, MAX_EIGENBASIS_CONDITION, exprb43
from dlcc.integration_choice import ATOL_PER_RTOL as ATOL_PER_RTOL  # re-exported: the integration choice's API
from dlcc.integration_choice import DEFAULT_ATOL as DEFAULT_ATOL
from dlcc.integration_choice import DEFAULT_RTOL as DEFAULT_RTOL
from dlcc.integration_choice import EXPONENTIAL_FROM_HZ as EXPONENTIAL_FROM_HZ
from dlcc.integration_choice import direction_step_s, integration_method, integration_tolerances
from dlcc.integration_choice import fastest_link_mode_hz as fastest_link_mode_hz
from dlcc.integrator import (
    CARRY_PAUSE_AT,
    RUNGE_KUTTA,
    STATUS_DONE,
    STATUS_ILL_CONDITIONED,
    STATUS_TOO_MANY_STEPS,
    Outputs,
    StepControl,
    closed_loop_outputs,
    new_carry,
)
from dlcc.parallel import thread_map
from dlcc.problem import Problem
from dlcc.run_failure import RunSetting, failure_message
from fem_model.arm import ArmModel

#: Safety cap on accepted steps per segment (a run needing more is reported, not hung).
MAX_STEPS = 5_000_000

#: The compiled integrators by ``[simulation] method``: the Runge–Kutta pairs and the exponential method.
INTEGRATORS = {**RUNGE_KUTTA, "exprb43": exprb43}


class RunStatus(StrEnum):
    """How a simulation ended (a ``str``: compares equal to, and serializes as, its value)."""

    COMPLETED = "completed"
    #: Left the small-deflection range, stopped being finite, or the controller's feed-forward ended.
    DIVERGED = "diverged"
    #: Needed more than :data:`MAX_STEPS` steps in a segment (stopped, not hung).
    STEP_LIMIT = "step_limit"
    #: Stopped at the end of its first violation of a constraint (``stop_at_violation``): the payload is
    #: infeasible whatever follows. The run ends at the last violated output instant of that violation.
    STOPPED_INFEASIBLE = "stopped_infeasible"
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

    def __post_init__(self) -> None:
        # a run is a result: read-only, as the model's arrays are, since one run can be handed to several designs
        # (dlcc.shared_runs) and several readers (figures, logs, the search) at once
        for name in SAMPLED_FIELDS:
            value = getattr(self, name)
            if isinstance(value, np.ndarray):
                value.flags.writeable = False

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
        return deviation_norm(self.tip_m, self.desired_tip_m)

    @property
    def peak_deviation_m(self) -> float:
        return float(self.deviation_norm_m.max())

    @property
    def torque_usage(self) -> np.ndarray:
        """|τ − (U⁺ + U⁻)/2| / ((U⁺ − U⁻)/2) = |τ + k2 θ̇| / k1, shape (k, N).

        1 on a bound; the torque is within U± exactly when this is ≤ 1.
        """
        return torque_usage(self.torque_nm, self.upper_bound_nm, self.lower_bound_nm)


def deviation_norm(tip_m: np.ndarray, desired_tip_m: np.ndarray) -> np.ndarray:
    """|tip − desired| [m] of tip positions (k, 2): shape (k,)."""
    return np.hypot(*(tip_m - desired_tip_m).T)


def torque_usage(torque_nm: np.ndarray, upper_bound_nm: np.ndarray, lower_bound_nm: np.ndarray) -> np.ndarray:
    """|τ − (U⁺ + U⁻)/2| / ((U⁺ − U⁻)/2) of torques and their bounds (k, N): 1 on a bound."""
    mid = 0.5 * (upper_bound_nm + lower_bound_nm)
    half = 0.5 * (upper_bound_nm - lower_bound_nm)
    return np.abs(torque_nm - mid) / half


def violated_samples(problem: Problem, tip_m: np.ndarray, desired_tip_m: np.ndarray, torque_nm: np.ndarray,
                     joint_rate_rad_s: np.ndarray) -> np.ndarray:
    """Which of k output samples violate a constraint of ``problem``: bool, shape (k,).

    Violated exactly where :func:`dlcc.capacity.verify` finds a negative margin: the deviation beyond the
    accuracy bound, a torque usage (eq. 14's bounds at the joint rates, (k, N)) above 1, or either not finite.
    """
    upper, lower = motor_bounds(problem, joint_rate_rad_s)
    usage = torque_usage(torque_nm, upper, lower)
    accuracy = deviation_norm(tip_m, desired_tip_m) / problem.case.dlcc.accuracy_bound_m
    return ~(accuracy <= 1.0) | ~rows_all(usage <= 1.0)  # a NaN is a violation


def last_kept_sample(violated: np.ndarray) -> int | None:
    """Where a run judged as it goes ends, from the violations of its samples so far: the last sample of its first
    violation (the sample before the first one that meets both constraints again), or None while that is not
    known (no violation yet, or it goes on)."""
    hits = np.flatnonzero(violated)
    if not len(hits):
        return None
    met = np.flatnonzero(~violated[hits[0]:])
    return int(hits[0] + met[0] - 1) if len(met) else None


def _violation_words(usage: np.ndarray, deviation_m: float, bound_m: float) -> str:
    """What is violated at a sample of torque usages ``usage`` (N,) and tip deviation ``deviation_m``, in words."""
    j = int(np.argmax(usage))
    if usage[j] > 1.0 or not np.isfinite(usage[j]):
        return f"joint {j + 1} needs {usage[j]:.4g} times its motor's torque"
    return f"the tip deviation {deviation_m:.4g} m exceeds the accuracy bound {bound_m:.4g} m"


def stopped_at_first_violation(run: SimulationResult, problem: Problem) -> SimulationResult | None:
    """``run`` judged by ``problem``'s motors and accuracy bound, ended after its first violation.

    What :func:`simulate` with ``stop_at_violation`` gives for a run that moves alike
    (:mod:`dlcc.shared_runs`): a completed run is cut at the end of its first violation (status
    ``STOPPED_INFEASIBLE``, :func:`last_kept_sample`) or returned whole; a run stopped under other bounds is cut
    there too, or None when it does not hold the end of ``problem``'s first violation (which only a simulation
    can find). Runs that did not complete otherwise are returned as they are.
    """
    judged = with_motor_bounds(run, problem)
    if run.status not in (RunStatus.COMPLETED, RunStatus.STOPPED_INFEASIBLE):
        return judged
    i = last_kept_sample(violated_samples(problem, judged.tip_m, judged.desired_tip_m, judged.torque_nm,
                                          judged.qd[:, problem.arm.theta_index]))
    if i is None:
        return judged if run.status == RunStatus.COMPLETED else None
    return _ended_at(judged, problem, i)


def _ended_at(run: SimulationResult, problem: Problem, i: int) -> SimulationResult:
    """``run`` up to and including its output sample ``i``, the last of its first violation."""
    k = i + 1
    cut = {name: getattr(run, name)[:k] for name in SAMPLED_FIELDS}
    bound = problem.case.dlcc.accuracy_bound_m
    usage, deviation = run.torque_usage[:k], run.deviation_norm_m[:k]
    margins = np.minimum(1.0 - deviation / bound, 1.0 - row_max(usage))
    first, deepest = int(np.flatnonzero(~(margins >= 0.0))[0]), int(np.argmin(margins))
    message = (f"stopped at t = {run.t_s[i]:.4g} s, at the end of its first violation, from t = "
               f"{run.t_s[first]:.4g} s (deepest at t = {run.t_s[deepest]:.4g} s: "
               f"{_violation_words(usage[deepest], deviation[deepest], bound)}): infeasible whatever follows")
    return replace(run, status=RunStatus.STOPPED_INFEASIBLE, message=message, **cut)


#: The fields of :class:`SimulationResult` sampled on the output grid (first axis).
SAMPLED_FIELDS = ("t_s", "q", "qd", "qdd", "torque_nm", "upper_bound_nm", "lower_bound_nm", "tip_m",
                   "desired_tip_m", "base_force_n", "desired_theta_rad")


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
    stop_at_violation: bool = False,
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
    stop_at_violation : bool
        Judge the run as it goes (every 1/:data:`JUDGEMENTS_PER_RUN` of the path), by the case's motors and
        accuracy bound, and end it at the end of its first violation of a constraint (status
        ``STOPPED_INFEASIBLE``, :func:`last_kept_sample`): all the exact search needs of an infeasible payload,
        the violation's depth included. Up to there the run is the full run's, to the bit (the integrator
        resumes where it paused); a violation that lasts to the path's end leaves the run completed.

    Returns
    -------
    SimulationResult
        Under ``[simulation] method = "auto"``, a run whose exponential integrator cannot use its Jacobian
        (:class:`dlcc.errors.IntegrationError`) is run again with DOP853 (at DOP853's default tolerances unless the
        case sets its own), and ``extras["integration_fallback"]`` says why; a method the case names raises
        instead.
    """
    start = time.perf_counter()
    try:
        return _simulate(problem, payload_kg, controller_payload_kg, arm, control, law, stop_at_violation, None)
    except IntegrationError as err:
        if problem.case.simulation.method != "auto":
            raise
        run = _simulate(problem, payload_kg, controller_payload_kg, arm, control, law, stop_at_violation, "dop853")
        rtol, atol = integration_tolerances(problem.case, "dop853")
        note = f"{err}; ran with DOP853 instead, at rtol {rtol:g}, atol {atol:g}"
        return replace(run, wall_time_s=time.perf_counter() - start,  # the attempt included
                       extras={**run.extras, "integration_fallback": note})


def _simulate(problem: Problem, payload_kg: float, controller_payload_kg: float | None, arm: ArmModel | None,
              control: str, law: ControlLaw | None, stop_at_violation: bool, method: str | None) -> SimulationResult:
    """:func:`simulate` with ``method``, if given, in place of the case's (the fallback's DOP853, at its default
    tolerances unless the case sets its own)."""
    start = time.perf_counter()
    if control not in MODES:
        raise DlccError(f"control must be one of {sorted(MODES)}, got {control!r}")
    mode = MODES[control]
    if law is None and arm is None and mode == 0 and controller_payload_kg in (None, payload_kg):
        shortcut = own_model_run(problem, payload_kg)  # the controller knows its closed loop on its own model
        if shortcut is not None:
            if stop_at_violation:
                shortcut = stopped_at_first_violation(shortcut, problem) or shortcut
            return replace(shortcut, wall_time_s=time.perf_counter() - start)
    plant = arm if arm is not None else problem.arm_with_payload(payload_kg)
    ctrl_kg = payload_kg if controller_payload_kg is None else float(controller_payload_kg)
    case_controller = law is None and mode == MODES["closed_loop"]  # under the case's [control] (run_failure)
    method_choice = method is None and control != "rigid_feedforward"  # [simulation] method picks this run's
    if law is None:
        law = run_law(problem, plant, ctrl_kg, mode)
    n = plant.n_q
    sim = problem.case.simulation
    n_u = 2 * (n - 2)
    copies = 2 if mode == 2 else 1  # mode 2 carries the nominal arm's state before the plant's
    tip_idx = _tip_state_index(plant) + (copies - 1) * n_u
    limits = sim.divergence_deflection_fraction * np.array([s.length_m for s in plant.links])

    method = method or integration_method(problem.case, control, law.kind, plant)
    options = StepControl(*integration_tolerances(problem.case, method), MAX_STEPS, tip_idx, limits,
                          direction_step_s(law.kind) if mode == 0 else DIRECTION_STEP_S)
    integrate = INTEGRATORS[method]
    t_grid = problem.t_s
    states = np.zeros((len(t_grid), copies * n_u))
    th = plant.theta_index - 2
    for c in range(copies):
        states[0, c * n_u + th] = problem.joint_ref[0, 0]
        states[0, c * n_u + (n - 2) + th] = problem.joint_ref[0, 1]
    y = states[0].copy()
    filled, n_rhs, status, message = 1, 0, RunStatus.COMPLETED, ""
    judge = _Judge(problem, plant, law, mode, states) if stop_at_violation else None
    last_kept = judge.check(filled) if judge is not None else None  # the run's end, once its violation ended
    horizon_s = law.ff_end_s  # a feed-forward table that ends early ends the run there
    for seg in problem.segments:
        if seg.t_start_s >= horizon_s or last_kept is not None:
            break
        t_stop = min(seg.t_end_s, horizon_s)
        sel = np.nonzero((t_grid > seg.t_start_s) & (t_grid <= t_stop))[0]
        rows = states[sel[0]:sel[-1] + 1] if len(sel) else states[:0]
        carry = new_carry(len(y), len(sel) + 1)  # len(sel) + 1: never pauses
        n_out = 0
        while True:
            if judge is not None:  # pause every judge.every samples, unless that is the segment's end
                pause_at = n_out + judge.every
                carry.values[CARRY_PAUSE_AT] = pause_at if pause_at < len(sel) else len(sel) + 1
            try:
                code, n_out, t_reached, y, evals = integrate(
                    mode, y, seg, t_stop, t_grid[sel], options, law, plant.arrays, rows, carry)
            except np.linalg.LinAlgError as exc:  # exprb43's eigenbasis of a defective or non-finite Jacobian
                raise IntegrationError(_unusable_linear_part(method, seg.t_start_s, t_stop, str(exc))) from None
            if code == STATUS_ILL_CONDITIONED:
                raise IntegrationError(_unusable_linear_part(method, t_reached, t_stop, "its eigenbasis is "
                                                             f"ill-conditioned (above {MAX_EIGENBASIS_CONDITION:.0e})"))
            n_rhs += evals
            if judge is not None:
                last_kept = judge.check(filled + n_out)
            if code != STATUS_DONE or last_kept is not None or t_reached >= t_stop:
                break
        filled += n_out
        if code != STATUS_DONE:
            status = RunStatus.STEP_LIMIT if code == STATUS_TOO_MANY_STEPS else RunStatus.DIVERGED
            message = failure_message(code, y, t_reached, (seg.t_start_s, t_stop), RunSetting(
                problem.case, plant, method, options, case_controller, method_choice))
            break
    if status == RunStatus.COMPLETED and last_kept is None and horizon_s < problem.duration_s:
        status, message = RunStatus.DIVERGED, feedforward_failure(law, problem)
    k = filled
    outputs = judge.outputs(k) if judge is not None else _outputs(problem, plant, law, states[:k], mode)
    result = SimulationResult(
        status=status, message=message, payload_kg=float(payload_kg), controller_payload_kg=ctrl_kg,
        **outputs, wall_time_s=0.0, n_rhs=int(n_rhs), control=TorqueSource(control))
    if last_kept is not None:
        result = _ended_at(result, problem, last_kept)
    return replace(result, wall_time_s=time.perf_counter() - start)


#: Judgements of a run that stops after its first violation (``stop_at_violation``): every 1/16 of its output
#: samples, and at least every :data:`JUDGE_MIN_SAMPLES`. A judgement (a pause of the integrator, the outputs'
#: checks) costs about 0.08 ms, 1–2 % of a run in all; a run is integrated on average 1/32 of its path beyond
#: the end of its first violation.
JUDGEMENTS_PER_RUN = 16
JUDGE_MIN_SAMPLES = 50


def simulate_batch(problem: Problem, payloads_kg: list[float], control: str = "closed_loop",
                   workers: int | None = None, stop_at_violation: bool = False) -> list[SimulationResult]:
    """Independent runs of ``problem`` at several payloads at once, in order (``stop_at_violation``: as
    :func:`simulate`'s).

    The compiled integrator releases the GIL, so the runs go to ``workers`` threads (default: the CPU
    count) and use every core; an interrupt cancels the queued ones (:func:`dlcc.parallel.thread_map`).
    """
    return thread_map(lambda m: simulate(problem, m, control=control, stop_at_violation=stop_at_violation),
                      list(payloads_kg),
                      workers or os.cpu_count() or 1)


def _unusable_linear_part(method: str, t_from_s: float, t_to_s: float, why: str) -> str:
    """The message of an :class:`IntegrationError` of the exponential method, between ``t_from_s`` and ``t_to_s``."""
    return (f"[simulation] method {method!r} cannot integrate this run at t = {t_from_s:.4g}–{t_to_s:.4g} s: the "
            f"Jacobian it integrates exactly cannot be used ({why}); use method \"dop853\" or \"auto\"")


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


class _Judge:
    """The outputs of a run computed as its samples come, and where its first violation ends."""

    def __init__(self, problem: Problem, plant: ArmModel, law: ControlLaw, mode: int, states: np.ndarray) -> None:
        k, n, n_j = len(states), plant.n_q, plant.n_links
        self.problem, self.plant, self.law, self.mode, self.states = problem, plant, law, mode, states
        self.rows = problem.reference_rows()
        self.out = _empty_outputs(k, n, n_j)
        self.done = 0
        self.violated = np.zeros(k, dtype=bool)
        self.every = max(JUDGE_MIN_SAMPLES, -(-k // JUDGEMENTS_PER_RUN))  # output samples between judgements

    def check(self, filled: int) -> int | None:
        """Compute the outputs of the samples up to ``filled``; the last of the first violation if it ended
        among them, else None."""
        a, b = self.done, filled
        if b <= a:
            return None
        view = Outputs(*(o[a:b] for o in self.out))
        closed_loop_outputs(self.mode, self.problem.t_s[a:b], self.states[a:b], self.rows[a:b], self.law,
                            self.plant.arrays, self.plant.base_mass_kg, view)
        self.done = b
        self.violated[a:b] = violated_samples(self.problem, view.tip, self.problem.desired_tip_m[a:b], view.tau,
                                              view.qd[:, self.plant.theta_index])
        return last_kept_sample(self.violated[:b])

    def outputs(self, k: int) -> dict:
        """The output fields of the first ``k`` samples (all computed by :meth:`check`)."""
        return _output_fields(self.problem, self.plant, tuple(o[:k] for o in self.out), k)


def _empty_outputs(k: int, n: int, n_j: int) -> Outputs:
    """:class:`Outputs` of k samples, n coordinates and N = ``n_j`` joints, to be filled."""
    return Outputs(np.empty((k, n)), np.empty((k, n)), np.empty((k, n)), np.empty((k, n_j)), np.empty((k, 2)),
                   np.empty((k, 2)))


def _outputs(problem: Problem, plant: ArmModel, law: ControlLaw, states: np.ndarray, mode: int = 0) -> dict:
    """Recompute τ, q̈, tip and base force at the output samples from the states."""
    k = len(states)
    n = plant.n_q
    n_j = plant.n_links
    t_ref = problem.reference_rows(k)
    out = _empty_outputs(k, n, n_j)
    closed_loop_outputs(mode, problem.t_s[:k], states, t_ref, law, plant.arrays, plant.base_mass_kg, out)
    return _output_fields(problem, plant, out, k)


def _output_fields(problem: Problem, plant: ArmModel, out: tuple, k: int) -> dict:
    """The sampled fields of a :class:`SimulationResult` from the outputs of its first ``k`` samples."""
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
