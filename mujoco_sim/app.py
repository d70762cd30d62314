"""Application layer of the MuJoCo cross-check: ``dlcc validate`` as a function that returns its result.

:func:`validate` runs :func:`mujoco_sim.validate.run_validation` with the run logs of both engines
(``with`` each :class:`dlcc.log.writer.RunLog`, so a failure or Ctrl-C closes them as failed or interrupted) and
writes ``validation.json``; the command line parses, shows progress and prints. Python users and
benchmarks call it the same way.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from dlcc.app import log_settings
from dlcc.case import Case, with_overrides
from dlcc.files import output_folder, write_text_atomic
from dlcc.log.writer import LogStatus, RunLog
from dlcc.problem import build_problem
from dlcc.simulation import SimulationResult
from mujoco_sim import settings_for
from mujoco_sim.mjcf import MujocoSettings, build_mjcf
from mujoco_sim.model import check_case_stability
from mujoco_sim.validate import (
    ANALYTIC_CUTOFF_HZ,
    ANALYTIC_ELEMENTS,
    ValidationResult,
    run_validation,
    validation_case,
)


@dataclass
class ValidationRun:
    """What :func:`validate` made.

    Attributes
    ----------
    validation : ValidationResult
    result : dict
        The content of ``validation.json``.
    path : Path
        ``validation.json``.
    logs : list of RunLog
        The run logs (analytic, MuJoCo), finishing in the background: :meth:`wait` before the process ends.
    """

    validation: ValidationResult
    result: dict
    path: Path
    logs: list[RunLog] = field(default_factory=list)

    def wait(self) -> None:
        """Block until every run log is written."""
        for log in self.logs:
            log.wait()


def validate(case: Case, case_text: str, out: Path, n_elements: int = ANALYTIC_ELEMENTS,
             component_cutoff_hz: float | None = None, settings: MujocoSettings | None = None, exact: bool = True,
             mujoco_dlcc: bool = True, logs: bool = True,
             on_simulation: Callable[[str, SimulationResult], None] | None = None) -> ValidationRun:
    """The MuJoCo cross-check of ``case`` with its logs ``out/analytic.mcap`` and ``out/mujoco.mcap`` (unless
    ``logs`` is False) and ``out/validation.json``.

    Bad overrides or MuJoCo settings (including a step beyond ``implicitfast``'s stability limit) raise a
    :class:`dlcc.errors.DlccError` before any file or folder is made; ``out`` is created then
    (:func:`dlcc.files.output_folder`). ``on_simulation(label, result)`` is called
    after every simulation of either engine (progress). Figures: :func:`mujoco_sim.validate.plot_validation`.
    """
    cutoff_hz = ANALYTIC_CUTOFF_HZ if component_cutoff_hz is None else component_cutoff_hz
    with_overrides(case, n_elements, cutoff_hz)  # a bad element count or cut-off: one message naming the field
    case = validation_case(case, n_elements, cutoff_hz)  # the analytic integration, which the log records
    settings = settings or settings_for(case)
    mjcf_text = build_mjcf(case, case.dlcc.initial_payload_kg, settings)  # bad settings fail here, before any log
    check_case_stability(case, settings)  # and a step too long for the integrator
    out = output_folder(out)  # only then the folder
    run_logs: dict[str, RunLog] = {}
    if logs:
        problem = build_problem(case, case_text, n_elements=n_elements, component_cutoff_hz=cutoff_hz)
        analytic = log_settings(problem, n_elements, cutoff_hz)  # what `dlcc run` records, and replay reads
        run_logs["analytic"] = RunLog(out / "analytic.mcap", "analytic", case.name, case_text, problem.arm,
                                      analytic)
        run_logs["mujoco"] = RunLog(out / "mujoco.mcap", "mujoco", case.name, case_text, problem.arm,
                                    {**analytic, "integrator": f"MuJoCo {settings.integrator}",
                                     **{f"mujoco.{k}": v for k, v in settings.__dict__.items()}})
        run_logs["mujoco"].add_attachment(f"{case.name}.xml", "application/xml", mjcf_text.encode())
    logged: set[int] = set()

    def progress(label: str, result: SimulationResult) -> None:
        if on_simulation is not None:
            on_simulation(label, result)
        if run_logs and "_search_" not in label and id(result) not in logged:  # a reused run is logged once
            logged.add(id(result))
            run_logs[result.engine].add_run(label, result)

    with contextlib.ExitStack() as stack:  # each log closed as failed or interrupted if validation raises
        for log in run_logs.values():
            stack.enter_context(log)
        v = run_validation(case, case_text, n_elements=n_elements, component_cutoff_hz=cutoff_hz,
                           settings=settings, exact=exact, mujoco_dlcc=mujoco_dlcc, on_simulation=progress)
        res = v.to_dict()
        path = out / "validation.json"
        write_text_atomic(path, json.dumps(res, indent=2, default=float) + "\n")
        for log in run_logs.values():  # they finish writing while the caller prints and draws
            log.close(LogStatus.COMPLETED, summary=res, wait=False)
    return ValidationRun(v, res, path, list(run_logs.values()))
