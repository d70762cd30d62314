"""Every controller on one case: robustness on the analytic model, agreement with MuJoCo, the DLCC on both.

For one case and each registered controller (:mod:`dlcc.controllers`) at its default gains,
:func:`controller_study` measures, at the case's initial load,

* the run on the controller's own 1-element model (the case's mesh);
* the analytic arm with ``plant_elements`` per link, reduced below ``plant_cutoff_hz``, as the plant and the
  controller from the case's problem (feedback linearization needs a model as fine as the plant: not run, see
  ``benchmarks/spillover.py``); the default, 8 elements below 1000 Hz, is the reference model of ``dlcc validate``,
  within 0.07 % of the full 8-element model (``docs/speed.md``) and 5–7 times cheaper than the full 4-element one;
* the controller's payload off by −20 % and +20 %;
* the same law on MuJoCo's measured state, compared with the analytic closed loop;

and the DLCC (paper method and exact search) of the analytic model and of MuJoCo under the law.
:func:`controller_markdown` turns the rows into the report's tables.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from dlcc.case import Case, with_controller
from dlcc.controllers import BY_NAME
from dlcc.errors import DlccError
from dlcc.parallel import thread_map
from dlcc.problem import Problem, build_problem
from dlcc.simulation import SimulationResult, simulate
from dlcc.study import RunLabel, StudyResult, run_study
from mujoco_sim.simulate import simulate_mujoco
from mujoco_sim.validate import Comparison, mujoco_simulator

#: Relative errors of the controller's payload in the robustness runs.
PAYLOAD_ERRORS = (-0.2, 0.2)


@dataclass(frozen=True)
class RunSummary:
    """Peak tip deviation [m] and peak joint error [rad] of one run, or why it stopped."""

    status: str
    message: str
    peak_deviation_m: float
    peak_joint_error_rad: float
    stopped_at_s: float

    @classmethod
    def of(cls, problem: Problem, run: SimulationResult, theta_index: np.ndarray | None = None) -> RunSummary:
        th = problem.arm.theta_index if theta_index is None else theta_index
        k = len(run.t_s)
        err = float(np.abs(run.q[:, th] - problem.joint_ref[:k, 0]).max())
        return cls(run.status, run.message, run.peak_deviation_m, err, float(run.t_s[-1]))

    def cell(self) -> str:
        if self.status != "completed":
            return f"**{self.status}** at t = {self.stopped_at_s:.3g} s"
        return f"{self.peak_deviation_m * 1e3:.2f} mm / {self.peak_joint_error_rad * 1e3:.2f} mrad"


@dataclass(frozen=True)
class DlccSummary:
    """The DLCC of one engine under one controller (None figures: the procedure could not run)."""

    status: str
    dlcc_kg: float | None = None
    dlcc_additional_kg: float | None = None
    exact_dlcc_kg: float | None = None
    binding: str = ""
    message: str = ""

    @classmethod
    def of(cls, study: StudyResult | str) -> DlccSummary:
        if isinstance(study, str):
            return cls("failed", message=study)
        c, ex = study.coefficients, study.exact
        b = None if ex is None else ex.binding
        bind = "" if b is None else (f"{b.constraint}" + (f" joint {b.joint}" if b.joint else "")
                                     + f", t = {b.time_s:.3g} s")
        return cls(study.status, c.dlcc_as_printed_kg, c.dlcc_additional_kg, None if ex is None else ex.payload_kg,
                   bind)

    def cell(self) -> str:
        if self.status == "failed":
            return f"failed: {self.message}"
        ex = "–" if self.exact_dlcc_kg is None else f"{self.exact_dlcc_kg:.3f}"
        return f"{self.dlcc_kg:.3f} / {self.dlcc_additional_kg:.3f} / {ex} ({self.binding or self.status})"


@dataclass(frozen=True)
class ControllerRow:
    """One controller on one case (see the module docstring)."""

    case: str
    controller: str
    gains: dict = field(repr=False)
    own_model: RunSummary
    finer_plant: RunSummary | None
    payload_error: dict[float, RunSummary]
    mujoco: dict | None
    analytic_dlcc: DlccSummary
    mujoco_dlcc: DlccSummary | None

    @property
    def exact_rel(self) -> float | None:
        """MuJoCo exact DLCC relative to the analytic one."""
        a = self.analytic_dlcc.exact_dlcc_kg
        m = None if self.mujoco_dlcc is None else self.mujoco_dlcc.exact_dlcc_kg
        return None if not a or m is None else (m - a) / a


#: The finer plant of the robustness runs: elements per link and component-mode cut-off [Hz] (``inf``: full mesh).
PLANT_ELEMENTS = 8
PLANT_CUTOFF_HZ = 1000.0


def plant_label(plant_elements: int, plant_cutoff_hz: float) -> str:
    """The finer plant in a table heading: "8 el. < 1000 Hz", or "4 el." for a full mesh."""
    return f"{plant_elements} el." + (f" < {plant_cutoff_hz:g} Hz" if math.isfinite(plant_cutoff_hz) else "")


def controller_study(case: Case, case_text: str, plant_elements: int = PLANT_ELEMENTS,
                     plant_cutoff_hz: float = PLANT_CUTOFF_HZ, mujoco: bool = True, mujoco_dlcc: bool = True,
                     exact: bool = True, progress: Callable[[str], None] | None = None,
                     known_studies: list[StudyResult] | None = None) -> list[ControllerRow]:
    """Run every controller on ``case`` (module docstring); ``progress(message)`` after each step.

    ``known_studies``: analytic studies already run (:func:`dlcc.study.run_study` with ``exact`` and its other
    defaults: the report's closed loop under the case's own controller). A controller whose case is one of theirs
    takes its analytic DLCC from it instead of running the same deterministic study again.

    The controllers run side by side, one thread each up to the CPU count (their runs release the GIL: the
    compiled integrator, MuJoCo's steps and rollouts), so that one controller's Python (MuJoCo's closed loop on
    the measured state steps from Python) overlaps another's simulations; the rows come in the order of
    :data:`dlcc.controllers.BY_NAME`. ``progress`` may be called from several threads, one call at a time.
    """
    report = progress or (lambda message: None)
    lock = threading.Lock()

    def note(message: str) -> None:
        with lock:
            report(message)

    def row(item: tuple[str, object]) -> ControllerRow:
        return _controller_row(case, case_text, *item, plant_elements, plant_cutoff_hz, mujoco, mujoco_dlcc, exact,
                               note, known_studies or [])

    items = list(BY_NAME.items())
    return thread_map(row, items, min(len(items), os.cpu_count() or 1))


def _controller_row(case: Case, case_text: str, name: str, module, plant_elements: int, plant_cutoff_hz: float,
                    mujoco: bool, mujoco_dlcc: bool, exact: bool, note: Callable[[str], None],
                    known_studies: list[StudyResult]) -> ControllerRow:
    """One controller's row of :func:`controller_study`."""
    c, text = with_controller(case, case_text, name)
    problem = build_problem(c, text)
    m = c.dlcc.initial_payload_kg
    # the analytic runs are independent: at once, on threads (the compiled integrator releases the GIL)
    jobs: list[Callable[[], SimulationResult]] = [partial(simulate, problem, m)]
    jobs += [partial(simulate, problem, m, controller_payload_kg=(1 + e) * m) for e in PAYLOAD_ERRORS]
    fine = None
    if name != "feedback_linearization":
        fine = build_problem(c, text, n_elements=plant_elements, component_cutoff_hz=plant_cutoff_hz)
        jobs.insert(0, partial(simulate, problem, m, arm=fine.arm_with_payload(m)))  # the longest first
    runs = thread_map(lambda job: job(), jobs, os.cpu_count() or 1)
    finer = None if fine is None else RunSummary.of(problem, runs.pop(0), fine.arm.theta_index)
    own = runs[0]
    wrong = {e: RunSummary.of(problem, r) for e, r in zip(PAYLOAD_ERRORS, runs[1:], strict=True)}
    note(f"{case.name} {name}: analytic runs")
    mj, known = None, {}
    if mujoco:
        r = simulate_mujoco(problem, m)
        known[m] = r
        mj = Comparison(RunLabel.INITIAL_LOAD, m, own, r).metrics()
        note(f"{case.name} {name}: MuJoCo run {r.status}")
    study = next((k for k in known_studies if k.problem.case == c and (k.exact is not None) == exact), None)
    study = study or run_study(problem, exact=exact)
    mj_dlcc = None
    if mujoco and mujoco_dlcc:
        try:
            sim = mujoco_simulator(None, "closed_loop", known)
            # the row reads the coefficients and the exact DLCC only (DlccSummary): no checks, so the search
            # seeded at the analytic capacity runs no verification payloads off its grid (two MuJoCo runs)
            mj_study: StudyResult | str = run_study(
                problem, exact=exact, simulator=sim, simulate_many=sim.many, checks=False,
                exact_near_kg=study.exact.payload_kg if study.exact is not None else None)
        except DlccError as err:  # e.g. the no-load run diverged: no coefficients to compute
            mj_study = str(err)
        mj_dlcc = DlccSummary.of(mj_study)
        note(f"{case.name} {name}: MuJoCo DLCC {mj_dlcc.status}")
    return ControllerRow(case.name, name, module.gains(problem, c.control), RunSummary.of(problem, own), finer, wrong,
                         mj, DlccSummary.of(study), mj_dlcc)


def controller_markdown(rows: list[ControllerRow], plant_elements: int = PLANT_ELEMENTS,
                        open_loop_exact_kg: dict[str, float | None] | None = None,
                        plant_cutoff_hz: float = PLANT_CUTOFF_HZ) -> list[str]:
    """The report's tables: robustness and MuJoCo agreement, then the DLCC on both engines."""
    plant = plant_label(plant_elements, plant_cutoff_hz)
    reduced = (f", reduced to its fixed-interface modes below {plant_cutoff_hz:g} Hz (docs/speed.md: 8 elements "
               "below 1000 Hz are within 0.07 % of the full 8-element model)") if math.isfinite(plant_cutoff_hz) else ""
    md = [f"Peak tip deviation / peak joint error at the case's initial load. *Plant {plant}*: the "
          f"analytic arm with {plant_elements} elements per link{reduced} as the plant, the controller from the "
          "case's 1-element problem. *Payload ±20 %*: the controller's payload off. *MuJoCo*: the same law on MuJoCo "
          "(a joint PD in the drive on MuJoCo's joint state with its feed-forward set-point held over each 0.5 ms "
          "period; the paper's law on the measured state every 0.5 ms), peak-deviation difference and deviation "
          "NRMSE against the analytic closed loop (targets 5 % and 0.10).", "",
          f"| case | controller | own model | plant {plant} | payload −20 % | payload +20 % | MuJoCo |",
          "|---|---|---|---|---|---|---|"]
    for r in rows:
        finer = "not run: needs a model as fine as the plant" if r.finer_plant is None else r.finer_plant.cell()
        mj = "–" if r.mujoco is None or r.mujoco["peak_deviation_rel"] is None else (
            f"{r.mujoco['mujoco_status']}: {r.mujoco['peak_deviation_rel']:+.1%} / {r.mujoco['deviation_nrmse']:.3f}")
        md.append(f"| {r.case} | {r.controller} | {r.own_model.cell()} | {finer} | "
                  f"{r.payload_error[PAYLOAD_ERRORS[0]].cell()} | {r.payload_error[PAYLOAD_ERRORS[1]].cell()} | {mj} |")
    md += ["", "DLCC per controller, C m_e / (1 + C) m_e / exact [kg] (binding of the exact search), analytic and "
           "MuJoCo; *closed / open* is the analytic exact DLCC over that of the open loop (rigid feed-forward, the "
           "same for every controller):", "",
           "| case | controller | analytic | MuJoCo | exact MuJoCo / analytic − 1 | closed / open |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        rel = "–" if r.exact_rel is None else f"{r.exact_rel:+.2%}"
        opened = (open_loop_exact_kg or {}).get(r.case)
        ex = r.analytic_dlcc.exact_dlcc_kg
        ratio = f"{ex / opened:.3f}" if ex and opened else "–"
        mj = "–" if r.mujoco_dlcc is None else r.mujoco_dlcc.cell()
        md.append(f"| {r.case} | {r.controller} | {r.analytic_dlcc.cell()} | {mj} | {rel} | {ratio} |")
    return md + [""]
