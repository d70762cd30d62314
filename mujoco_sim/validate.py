"""Analytic model vs MuJoCo: the comparison behind ``dlcc validate``.

For one case, :func:`run_validation`

1. measures the first clamped frequency of every link: Euler–Bernoulli, the analytic finite
   elements, the MuJoCo rod (free vibration);
2. runs the analytic DLCC study (paper method and exact search) at a converged element count;
3. at the no-load, initial-load and analytic exact-DLCC payloads runs MuJoCo three ways
   (:data:`MODES`) and compares each with the analytic closed-loop run:

   * ``joint_servo``: stiff joint servos along θ_d, the *ideal* closed loop, which is what eq. 9
     achieves exactly on its own model (θ ≡ θ_d); torques measured from MuJoCo;
   * ``torque_replay``: the analytic closed-loop torques applied open loop;
   * ``closed_loop``: the case's controller (:mod:`dlcc.controllers`; by default the paper's, eqs. 9–10,
     with the analytic model) on the measured MuJoCo state;
4. runs the DLCC procedure (paper method and exact search) on MuJoCo with ``joint_servo`` and
   ``closed_loop``. (With ``torque_replay`` the torques would be the analytic ones by construction.)

Metrics (on the common output grid):

* ``deviation_nrmse`` = RMS over time of |e_analytic − e_mujoco| (tip-deviation vectors) divided
  by the analytic peak |e|;
* ``torque_nrmse`` per joint = RMS(τ_analytic − τ_mujoco) / max |τ_analytic|;
* ``peak_deviation_m`` of each model, and their relative difference.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dlcc.capacity import capacity_ending
from dlcc.case import Case
from dlcc.coefficients import json_number
from dlcc.controllers import runs_in_drive
from dlcc.errors import DlccError
from dlcc.parallel import thread_pool
from dlcc.problem import Problem, build_problem, case_arm
from dlcc.report import controller_dict, format_number
from dlcc.simulation import SimulationResult, integration_method, integration_tolerances, simulate
from dlcc.study import RunLabel, StudyResult, expected_simulations, run_study
from fem_model.modes import euler_bernoulli_frequencies_hz, link_frequencies_hz
from mujoco_sim import settings_for
from mujoco_sim.mjcf import MujocoSettings
from mujoco_sim.rod import cantilever_frequency_hz
from mujoco_sim.simulate import simulate_mujoco, simulate_mujoco_batch

#: Agreement targets of issue 3.
TARGETS = {"deviation_nrmse": 0.10, "peak_deviation_rel": 0.05, "exact_dlcc_rel": 0.05, "frequency_rel": 0.01}


@dataclass(frozen=True)
class Comparison:
    """Analytic vs one MuJoCo run at one payload."""

    label: str
    payload_kg: float
    analytic: SimulationResult = field(repr=False)
    mujoco: SimulationResult = field(repr=False)

    def metrics(self) -> dict:
        a, m = self.analytic, self.mujoco
        k = int(np.searchsorted(a.t_s, m.t_s[-1] + 1e-9))  # analytic samples inside the MuJoCo run
        on = lambda x: _on_times(a.t_s[:k], m.t_s, x)  # noqa: E731  (MuJoCo series at the analytic times)
        da, dm = a.deviation_m[:k], on(m.deviation_m)
        peak_a = float(np.hypot(*da.T).max())
        peak_m = float(np.hypot(*dm.T).max())
        tau_scale = np.maximum(np.abs(a.torque_nm[:k]).max(axis=0), 1e-12)
        return {
            "payload_kg": self.payload_kg, "mujoco_status": m.status, "mujoco_message": m.message,
            "compared_until_s": float(a.t_s[k - 1]),
            "peak_deviation_m": {"analytic": peak_a, "mujoco": peak_m},
            # None when there is nothing to compare against (MuJoCo stopped before the first output sample)
            "peak_deviation_rel": (peak_m - peak_a) / peak_a if peak_a > 0 else None,
            "deviation_nrmse": (float(np.sqrt(np.mean(np.sum((da - dm) ** 2, axis=1))) / peak_a) if peak_a > 0
                                else None),
            "torque_nrmse": (np.sqrt(np.mean((a.torque_nm[:k] - on(m.torque_nm)) ** 2, axis=0))
                             / tau_scale).tolist(),
            "base_tracking_error_m": m.extras.get("base_tracking_error_m"),
            "timing_s": {"analytic": a.wall_time_s, "mujoco": m.wall_time_s},
            "wall_time_per_simulated_s": {"analytic": a.wall_time_s / a.t_s[-1],
                                          "mujoco": m.extras.get("wall_time_per_sim_s")},
        }


@dataclass(frozen=True)
class ValidationResult:
    """Everything ``dlcc validate`` computes; :meth:`to_dict` is ``validation.json``."""

    case: Case = field(repr=False)
    problem: Problem = field(repr=False)
    settings: MujocoSettings
    frequencies: list[dict]
    analytic_study: StudyResult = field(repr=False)
    comparisons: dict[str, list[Comparison]] = field(repr=False)
    mujoco_studies: dict[str, StudyResult | str] = field(repr=False)
    timing_s: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        def dlcc(study: StudyResult | str) -> dict:
            if isinstance(study, str):  # the procedure could not run: why
                return {"status": "failed", "message": study, "dlcc_kg": None, "dlcc_additional_kg": None,
                        "load_coefficient": None, "exact_dlcc_kg": None, "exact_binding": None}
            c, e = study.coefficients, study.exact
            return {"status": study.status, "dlcc_kg": c.dlcc_as_printed_kg,
                    "dlcc_additional_kg": c.dlcc_additional_kg, "load_coefficient": c.coefficient,
                    "exact_dlcc_kg": e.payload_kg if e is not None else None,
                    "exact_binding": None if e is None or e.binding is None else _binding(e.binding),
                    # what ended the capacity, where no constraint did (dlcc.capacity.capacity_ending)
                    "exact_status": None if e is None else e.status,
                    "exact_upper_kg": None if e is None or not math.isfinite(e.upper_kg) else e.upper_kg,
                    "exact_upper_failure": "" if e is None else e.upper_failure,
                    "timing_s": study.timing_s["total"]}

        analytic = dlcc(self.analytic_study)
        models = {"analytic": analytic, **{f"mujoco_{k}": dlcc(v) for k, v in self.mujoco_studies.items()}}
        for key, val in models.items():
            if key != "analytic" and val["exact_dlcc_kg"] is not None and analytic["exact_dlcc_kg"]:
                val["exact_dlcc_rel"] = (val["exact_dlcc_kg"] - analytic["exact_dlcc_kg"]) / analytic["exact_dlcc_kg"]
        s = self.settings
        method = integration_method(self.problem.case, arm=self.problem.arm)
        rtol, atol = integration_tolerances(self.problem.case, method)
        analytic_runs = {**self.analytic_study.runs,
                         **{c.label: c.analytic for comps in self.comparisons.values() for c in comps}}
        fallbacks = {str(label): r.extras["integration_fallback"] for label, r in analytic_runs.items()
                     if "integration_fallback" in r.extras}
        return {
            "case": self.case.name,
            "controller": controller_dict(self.problem),
            "analytic_elements_per_link": [lk.n_elements for lk in self.problem.arm.links],
            "analytic_component_modes": [lk.component_modes for lk in self.problem.arm.links],
            "analytic_component_cutoff_hz": self.problem.component_cutoff_hz,
            # runs whose exponential method fell back to DOP853 (run label: why, and at which tolerances)
            "analytic_integration": {"method": method, "rtol": rtol, "atol": atol, "fallbacks": fallbacks},
            "case_elements_per_link": [lk.n_elements for lk in self.case.links],
            "mujoco": {"link_model": s.link_model, "segments_per_link": s.segments_per_link, "timestep_s": s.timestep_s,
                       "control_period_s": s.control_period_s, "integrator": s.integrator,
                       "constraint_timeconst_s": s.constraint_timeconst_s, "base_armature_kg": s.base_armature_kg},
            "targets": TARGETS,
            "first_clamped_frequency_hz": self.frequencies,
            **{mode: {c.label: c.metrics() for c in comps} for mode, comps in self.comparisons.items()},
            "dlcc": models,
            "timing_s": self.timing_s,
        }


def _on_times(t: np.ndarray, t_src: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Columns of ``x`` (sampled at ``t_src``) at times ``t``; no interpolation when the grids coincide."""
    if len(t) == len(t_src) and np.allclose(t, t_src, atol=1e-9):
        return x
    return np.stack([np.interp(t, t_src, x[:, c]) for c in range(x.shape[1])], axis=1)


def _binding(b) -> dict:
    return {"constraint": b.constraint, "joint": b.joint, "time_s": b.time_s}


def link_frequency_table(case: Case, problem: Problem, settings: MujocoSettings) -> list[dict]:
    """First clamped–free frequency of every link: Euler–Bernoulli, finite elements, MuJoCo rod."""
    rows = []
    for i, link in enumerate(case.links):
        eb = float(euler_bernoulli_frequencies_hz(link.length_m, link.mass_per_length_kg_m,
                                                  link.youngs_modulus_pa * link.area_moment_m4, 1)[0])
        fe = float(link_frequencies_hz(problem.arm, i)[0])
        mj = cantilever_frequency_hz(link, settings)
        rows.append({"link": i + 1, "euler_bernoulli_hz": eb, "analytic_hz": fe, "mujoco_hz": mj,
                     "analytic_rel": fe / eb - 1.0, "mujoco_rel": mj / eb - 1.0})
    return rows


#: MuJoCo runs compared with the analytic closed loop, and those the DLCC procedure also runs on.
MODES = ("joint_servo", "torque_replay", "closed_loop")
DLCC_MODES = ("joint_servo", "closed_loop")


def mujoco_simulator(settings: MujocoSettings, control: str, known: dict[float, SimulationResult] | None = None
                     ) -> Callable[[Problem, float], SimulationResult]:
    """``simulator(problem, payload_kg)`` running MuJoCo with ``control`` (torque replay: of the analytic run).

    ``known`` runs (by payload) are returned instead of being simulated again; the simulator's
    ``known`` attribute is that dict, which later runs (its own and the caller's) extend. Its ``many`` attribute
    is the matching ``simulate_many`` of :func:`dlcc.study.run_study`: open-loop controls and the
    closed loop of a drive law run as one parallel rollout (:func:`mujoco_sim.simulate.simulate_mujoco_batch`),
    a closed loop on the measured state one run after the other (its Python step loop holds the GIL).
    """
    cache = dict(known or {})

    def many(problem: Problem, payloads_kg: list[float]) -> list[SimulationResult]:
        todo = list(dict.fromkeys(m for m in payloads_kg if m not in cache))
        if todo and control == "closed_loop" and not runs_in_drive(problem):
            for m in todo:
                cache[m] = simulate_mujoco(problem, m, settings, control=control)
        elif todo:
            sources = [simulate(problem, m) for m in todo] if control == "torque_replay" else None
            cache.update(zip(todo, simulate_mujoco_batch(problem, todo, settings, control, sources), strict=True))
        return [cache[m] for m in payloads_kg]

    def run(problem: Problem, payload_kg: float) -> SimulationResult:
        return many(problem, [payload_kg])[0]

    run.many = many
    run.known = cache
    return run


def expected_validation_runs(case: Case, exact: bool = True, mujoco_dlcc: bool = True) -> int:
    """Estimated number of runs :func:`run_validation` reports (for its progress bar).

    The analytic study's runs but its search's, one comparison per mode and payload (no load, initial
    load, exact DLCC), and both MuJoCo DLCC procedures in full (their exact searches seeded with two runs).
    """
    payloads = 3 if exact else 2
    analytic = 4 + (1 if exact else 0)
    mujoco = 2 * (expected_simulations(case, exact) + (2 if exact else 0)) if mujoco_dlcc else 0
    return analytic + len(MODES) * payloads + mujoco


#: The analytic model validate compares with MuJoCo: 8 elements per link reduced to the fixed-interface modes
#: below 1000 Hz (two per link on the shipped cases), within 0.07 % of the full 8-element model in peak deviation
#: and peak torques on all three cases at 1/50 of its cost (docs/speed.md); the full 4-element model is 0.6 % off.
ANALYTIC_ELEMENTS = 8
ANALYTIC_CUTOFF_HZ = 1000.0

#: Integration tolerances (rtol, atol) of the analytic side of a validation for each method, unless the case file
#: sets its own. The torque replay drives MuJoCo open loop with the analytic torques, whose error integrates into
#: the joint angles, so the validation integrates tighter than a design run. Measured on the validation model
#: (8 elements per link reduced below 1000 Hz), the no-load and initial-load replays of the three cases against the
#: replay of a reference run (DOP853 at rtol 1e-11): DOP853 at rtol 1e-6 (atol 1e-8) drifted case 3's no-load
#: replay by +0.69 % of its peak deviation, at 1e-7 (atol 1e-9) by at most 0.06 %; the exponential method at 1e-6
#: (atol 1e-8) by at most 0.03 %, with torques within 2.3e-5 N·m of the reference (DOP853 at 1e-7: 9.9e-5 N·m)
#: in 0.15-0.7 of DOP853's time at 1e-7 (docs/speed.md, "The validation's analytic side under the exponential
#: method").
VALIDATION_TOLERANCES = {"dopri5": (1e-7, 1e-9), "dop853": (1e-7, 1e-9), "exprb43": (1e-6, 1e-8)}


def validation_case(case: Case, n_elements: int = ANALYTIC_ELEMENTS,
                    component_cutoff_hz: float = ANALYTIC_CUTOFF_HZ) -> Case:
    """``case`` with the validation's integration (:data:`VALIDATION_TOLERANCES`) for the analytic model of
    ``n_elements`` per link reduced below ``component_cutoff_hz`` (``inf``: the full mesh).

    The method is the one ``"auto"`` chooses for the closed loop on that model
    (:func:`dlcc.simulation.integration_method`) or the one the case names, and the tolerances that method's where
    the case sets none. Under ``"auto"``, where that choice is the exponential method (the paper's law on a model
    whose fastest link mode is at least its ``EXPONENTIAL_FROM_HZ``, 200 Hz; the joint PD's on a model of 1000 Hz and
    more; the finite-element feed-forward's on every model), the case keeps ``"auto"``, so that a
    Jacobian the method cannot use still falls back to DOP853 (then at the exponential method's rtol 1e-6, looser
    than DOP853's 1e-7: the run's ``integration_fallback`` note and ``validation.json``'s
    ``analytic_integration.fallbacks`` say so). Any other choice is written into the case: DOP853 for the paper's law
    on links softer than 200 Hz, DOPRI5 for the joint PD on links softer than 1000 Hz. A
    tolerance the case sets is its author's choice and is kept; where it sets only rtol, atol is rtol /
    ``ATOL_PER_RTOL``, as in every run."""
    sim = case.simulation
    method = sim.method
    update: dict = {}
    if method == "auto":
        method = integration_method(case, arm=case_arm(case, n_elements, component_cutoff_hz))
        if method != "exprb43":
            update["method"] = method
    rtol, atol = VALIDATION_TOLERANCES[method]
    if sim.rtol is None:  # a case that sets only rtol gets rtol / ATOL_PER_RTOL, as in every run
        update["rtol"] = rtol
        if sim.atol is None:
            update["atol"] = atol
    return case.model_copy(update={"simulation": sim.model_copy(update=update)}) if update else case


def run_validation(case: Case, case_text: str, n_elements: int = ANALYTIC_ELEMENTS,
                   settings: MujocoSettings | None = None,
                   exact: bool = True, mujoco_dlcc: bool = True,
                   on_simulation: Callable[[str, SimulationResult], None] | None = None,
                   component_cutoff_hz: float | None = None) -> ValidationResult:
    """Compare the analytic model (``n_elements`` per link) with MuJoCo on ``case``.

    Parameters
    ----------
    case, case_text : the case
    n_elements : int
        Analytic elements per link.
    component_cutoff_hz : float, optional
        Reduce the analytic links to their fixed-interface modes below it (``inf``: the full mesh);
        default :data:`ANALYTIC_CUTOFF_HZ`.
    settings : MujocoSettings, optional
        Default: the case's ``[mujoco]`` table.
    exact : bool
        Run the exact capacity searches (analytic and MuJoCo).
    mujoco_dlcc : bool
        Run the DLCC procedure on MuJoCo too.
    on_simulation : callable, optional
        ``on_simulation(label, result)`` after every simulation (progress, logs). Labels are the run
        names of the logs: the analytic study's (``no_load``, ..., ``exact_dlcc``); for MuJoCo
        (``result.engine == "mujoco"``) the joint-servo runs at the compared payloads carry the
        same names (so ``dlcc replay analytic.mcap mujoco.mcap`` pairs them), the others
        ``torque_replay_<payload>``, ``closed_loop_<payload>`` and ``<mode>_dlcc_<run>``. It is called
        from several threads (MuJoCo runs overlap the analytic study), one call at a time.
    """
    t0 = time.perf_counter()
    cutoff_hz = ANALYTIC_CUTOFF_HZ if component_cutoff_hz is None else component_cutoff_hz
    case = validation_case(case, n_elements, cutoff_hz)
    settings = settings or settings_for(case)
    problem = build_problem(case, case_text, n_elements=n_elements, component_cutoff_hz=cutoff_hz)
    report = on_simulation or (lambda label, r: None)
    lock = threading.Lock()  # runs finish on several threads (the overlapped and side-by-side work below)

    def note(label: str, r: SimulationResult) -> None:
        with lock:
            report(label, r)

    freqs = link_frequency_table(case, problem, settings)
    t_freq = time.perf_counter()
    m_e = case.dlcc.initial_payload_kg
    sims = {key: mujoco_simulator(settings, key) for key in DLCC_MODES}
    first = {RunLabel.NO_LOAD: 0.0, RunLabel.INITIAL_LOAD: m_e}
    with thread_pool(2) as pool:
        # MuJoCo work that needs nothing more from the analytic study than it has run so far goes beside it
        # (the integrator and the rollouts release the GIL): the comparisons and the paper-method runs at once,
        # the torque replays of the no-load and initial-load runs as soon as those exist
        early = pool.submit(_early_mujoco_runs, problem, settings, m_e, sims if mujoco_dlcc else {})
        replays: dict[str, Future] = {}
        done: dict[str, SimulationResult] = {}

        def on_analytic(label: str, r: SimulationResult) -> None:
            if "_search_" not in label:
                note(label, r)
            if label in first and not replays:
                done[label] = r
                if len(done) == len(first):
                    replays["first"] = pool.submit(_comparison_runs, problem, settings, first, ("torque_replay",),
                                                   dict(done))

        study = run_study(problem, exact=exact, on_simulation=on_analytic)
        if RunLabel.EXACT_DLCC in study.runs:
            note(RunLabel.EXACT_DLCC, study.runs[RunLabel.EXACT_DLCC])
        t_analytic = time.perf_counter()
        payloads = dict(first)
        if study.exact is not None and study.exact.payload_kg > 0.0:
            payloads[RunLabel.EXACT_DLCC] = study.exact.payload_kg
        analytic = {label: study.runs.get(label) or simulate(problem, m) for label, m in payloads.items()}
        late = {label: m for label, m in payloads.items() if label not in first}
        late_replay = pool.submit(_comparison_runs, problem, settings, late, ("torque_replay",), analytic)
        runs = early.result()
        for mode, more in _comparison_runs(problem, settings, late, ("joint_servo", "closed_loop"), {}).items():
            runs[mode].update(more)
        for key, sim in sims.items():
            sim.known.update({payloads[label]: r for label, r in runs[key].items()})
        runs["torque_replay"] = {**replays["first"].result()["torque_replay"], **late_replay.result()["torque_replay"]}
        comparisons: dict[str, list[Comparison]] = {mode: [] for mode in MODES}
        for mode in MODES:
            for label, m in payloads.items():
                r = runs[mode][label]
                note(label if mode == "joint_servo" else f"{mode}_{label}", r)
                comparisons[mode].append(Comparison(label, m, analytic[label], r))
        t_compare = time.perf_counter()
        studies: dict[str, StudyResult | str] = {}
        if mujoco_dlcc:  # the two DLCC procedures side by side
            seed = study.exact.payload_kg if study.exact is not None else None
            futures = {key: pool.submit(_mujoco_study, problem, sims[key], key, exact, seed, note)
                       for key in DLCC_MODES}
            studies = {key: f.result() for key, f in futures.items()}
    t_end = time.perf_counter()
    timing = {"frequencies": t_freq - t0, "analytic_study": t_analytic - t_freq,
              "comparison_runs": t_compare - t_analytic, "mujoco_dlcc": t_end - t_compare, "total": t_end - t0}
    return ValidationResult(case, problem, settings, freqs, study, comparisons, studies, timing)


def _comparison_runs(problem: Problem, settings: MujocoSettings, payloads: dict[str, float], modes: tuple[str, ...],
                     sources: dict[str, SimulationResult]) -> dict[str, dict[str, SimulationResult]]:
    """MuJoCo runs per mode and payload label: a parallel rollout per mode, but a closed loop on the measured state.

    ``sources`` are the analytic runs (by label) whose torques a ``torque_replay`` replays.
    """
    out: dict[str, dict[str, SimulationResult]] = {}
    labels, masses = list(payloads), list(payloads.values())
    for mode in modes:
        if not masses:
            out[mode] = {}
        elif mode == "closed_loop" and not runs_in_drive(problem):
            out[mode] = {label: simulate_mujoco(problem, m, settings, control=mode) for label, m in payloads.items()}
        else:
            src = [sources[label] for label in labels] if mode == "torque_replay" else None
            out[mode] = dict(zip(labels, simulate_mujoco_batch(problem, masses, settings, mode, src), strict=True))
    return out


def _early_mujoco_runs(problem: Problem, settings: MujocoSettings, m_e: float,
                       sims: dict[str, Callable]) -> dict[str, dict[str, SimulationResult]]:
    """What MuJoCo can run before the analytic study ends: the comparisons at no load and at ``m_e``, then the
    paper-method part of each DLCC procedure in ``sims`` (its runs stay in the simulator's ``known``)."""
    runs = _comparison_runs(problem, settings, {RunLabel.NO_LOAD: 0.0, RunLabel.INITIAL_LOAD: m_e},
                            ("joint_servo", "closed_loop"), {})
    for key, sim in sims.items():
        sim.known.update({0.0: runs[key][RunLabel.NO_LOAD], m_e: runs[key][RunLabel.INITIAL_LOAD]})
        try:
            run_study(problem, exact=False, simulator=sim, simulate_many=sim.many)
        except DlccError:  # reported when the procedure runs in full (_mujoco_study)
            pass
    return runs


def _mujoco_study(problem: Problem, sim: Callable, key: str, exact: bool, seed_kg: float | None,
                  note: Callable[[str, SimulationResult], None]) -> StudyResult | str:
    """The DLCC procedure on MuJoCo under ``key`` with simulator ``sim`` (its known runs are reused), its exact
    search seeded at ``seed_kg``."""
    try:
        return run_study(problem, exact=exact, simulator=sim, simulate_many=sim.many, exact_near_kg=seed_kg,
                         on_simulation=lambda label, r: note(f"{key}_dlcc_{label}", r))
    except DlccError as err:  # e.g. the no-load run diverged: no coefficients to compute
        return str(err)


def summary_table(res: dict) -> str:
    """Side-by-side text table of ``validation.json``."""
    own = res.get("case_elements_per_link")
    modes, cutoff = res.get("analytic_component_modes"), res.get("analytic_component_cutoff_hz")
    reduced = ("" if cutoff is None else
               f" reduced to {modes} fixed-interface modes below {cutoff:g} Hz")
    why = ("" if own is None or own == res["analytic_elements_per_link"] else
           f" (converged, against the independent engine; the case and `dlcc run` use {own}: --elements and "
           "--cutoff to change)")
    integration = res.get("analytic_integration")
    tolerances = "" if not integration else f" ({integration['method']} at rtol {integration['rtol']:g})"
    lines = [f"validation of {res['case']}: analytic {res['analytic_elements_per_link']} elements/link{reduced}{why}"
             f"{tolerances}, MuJoCo "
             f"{res['mujoco'].get('link_model', 'flex')}, {res['mujoco']['segments_per_link']} segments/link, "
             f"{res['mujoco']['integrator'].split(' ')[0]} h = {res['mujoco']['timestep_s']:g} s, "
             f"control every {res['mujoco']['control_period_s']:g} s", "",
             "first clamped frequency [Hz]   Euler-Bernoulli   analytic FE        MuJoCo link"]
    for f in res["first_clamped_frequency_hz"]:
        lines.append(f"  link {f['link']}                      {f['euler_bernoulli_hz']:8.3f}   "
                     f"{f['analytic_hz']:8.3f} ({f['analytic_rel']:+.2%})  "
                     f"{f['mujoco_hz']:8.3f} ({f['mujoco_rel']:+.2%})")
    lines += ["", f"{'run':34s} {'peak dev analytic':>17s} {'MuJoCo':>9s} {'rel':>7s} {'dev NRMSE':>9s} "
              f"{'torque NRMSE by joint':>21s} {'base error [m]':>14s}"]
    for mode in MODES:
        for label, c in res[mode].items():
            pk = c["peak_deviation_m"]
            tq = " ".join(f"{x:.3f}" for x in c["torque_nrmse"])
            rel = "–" if c["peak_deviation_rel"] is None else f"{c['peak_deviation_rel']:+.1%}"
            nrmse = "–" if c["deviation_nrmse"] is None else f"{c['deviation_nrmse']:.3f}"
            lines.append(f"{mode + ' ' + label:34s} {pk['analytic'] * 1e3:14.2f} mm {pk['mujoco'] * 1e3:6.2f} mm "
                         f"{rel:>7s} {nrmse:>9s} {tq:>21s} "
                         f"{c['base_tracking_error_m']:14.1e}" + ("" if c["mujoco_status"] == "completed"
                                                                 else f"  [{c['mujoco_status']}]"))
    lines += ["", f"{'DLCC [kg]':20s} {'C m_e':>9s} {'(1+C) m_e':>10s} {'exact':>9s}  binding"]
    for key, d in res["dlcc"].items():
        if d["status"] == "failed":
            lines.append(f"{key:20s} failed: {d['message']}")
            continue
        b = d["exact_binding"]
        bind = "" if b is None else f"{b['constraint']}, joint {b['joint']}, t = {b['time_s']:.3f} s"
        prefix, bind = capacity_ending(d.get("exact_status"), bind, d.get("exact_upper_failure", ""),
                                       json_number(d.get("exact_upper_kg")), detail=False)
        ex = "-" if d["exact_dlcc_kg"] is None else prefix + format_number(d["exact_dlcc_kg"], ".3f")
        if d["status"] == "infeasible_without_load":  # C m_e would be a negative mass: no payload at all
            lines.append(f"{key:20s} {'–':>9s} {'–':>10s} {ex:>9s}  {bind} (infeasible without load, C = "
                         f"{format_number(d['load_coefficient'], '.4g')})")
        else:
            kg, add_kg = format_number(d["dlcc_kg"], ".3f"), format_number(d["dlcc_additional_kg"], ".3f")
            lines.append(f"{key:20s} {kg:>9s} {add_kg:>10s} {ex:>9s}  {bind}")
    return "\n".join(lines)


def plot_validation(v: ValidationResult, out: Path) -> list[Path]:
    """Overlay figures: tip deviation, torques and tip deflections, analytic vs MuJoCo, per payload."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dlcc.plots import save_figure

    files = []
    arm = v.problem.arm
    comps = v.comparisons
    for sv, rp, cl in zip(comps["joint_servo"], comps["torque_replay"], comps["closed_loop"]):
        a = cl.analytic
        fig, axes = plt.subplots(2 + arm.n_links, 2, figsize=(11, 3 + 2.2 * arm.n_links), sharex=True)
        runs = (("analytic, closed loop", a, "k-"), ("MuJoCo, joint servo (ideal closed loop)", sv.mujoco, "C2-"),
                ("MuJoCo, analytic torques replayed", rp.mujoco, "C0--"),
                (f"MuJoCo, {v.case.control.type}", cl.mujoco, "C3:"))
        for name, r, style in runs:
            if not r.completed:  # clipped to the analytic run's scale below, so say it in the legend
                name += f" — {r.status} at t = {r.t_s[-1]:.3g} s"
            axes[0, 0].plot(r.t_s, r.deviation_norm_m * 1e3, style, label=name, lw=1)
            axes[0, 1].plot(r.t_s, r.deviation_m[:, 1] * 1e3, style, lw=1)
            for j in range(min(arm.n_links, 2)):  # the first two joints (the paper's arms have two)
                axes[1, j].plot(r.t_s, r.torque_nm[:, j], style, lw=1)
            for i in range(arm.n_links):
                row = 2 + i
                tip = arm.link_flex_slice(i).stop - 2
                axes[row, 0].plot(r.t_s, r.q[:, tip] * 1e3, style, lw=1)
                axes[row, 1].plot(r.t_s, r.q[:, tip + 1] * 1e3, style, lw=1)
        bound = v.case.dlcc.accuracy_bound_m * 1e3
        axes[0, 0].axhline(bound, color="grey", lw=0.8)
        axes[0, 0].set_ylabel("|tip deviation| [mm]")
        axes[0, 1].set_ylabel("tip deviation, y [mm]")
        axes[1, 0].set_ylabel("τ1 [N·m]")
        axes[1, 1].set_ylabel("τ2 [N·m]")
        for i in range(arm.n_links):
            axes[2 + i, 0].set_ylabel(f"link {i + 1} tip\ndeflection [mm]")
            axes[2 + i, 1].set_ylabel(f"link {i + 1} tip\nslope [mrad]")
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        top = 3 * max(np.abs(a.deviation_norm_m).max(), 1e-6) * 1e3
        for ax in axes[0]:
            ax.set_ylim(-top if ax is axes[0, 1] else 0, top)
        # the other rows are scaled to the analytic run (a diverging MuJoCo run would hide the agreement)
        scale = [np.abs(a.torque_nm[:, j]).max() for j in range(min(arm.n_links, 2))]
        for j, sc in enumerate(scale):
            axes[1, j].set_ylim(-1.5 * sc, 1.5 * sc)
        for i in range(arm.n_links):
            tip = arm.link_flex_slice(i).stop - 2
            for c in range(2):
                sc = 1.5 * max(np.abs(a.q[:, tip + c]).max(), 1e-9) * 1e3
                axes[2 + i, c].set_ylim(-sc, sc)
        axes[0, 0].legend(fontsize=8)
        fig.suptitle(f"{v.case.name}: analytic vs MuJoCo, payload {cl.payload_kg:.3f} kg ({cl.label})")
        files.append(save_figure(fig, out / f"validation_{cl.label}.png"))
    return files
