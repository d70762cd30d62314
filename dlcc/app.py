"""Application layer: what a command does, as functions that return result objects.

The command line (:mod:`dlcc.cli`) parses arguments, calls these and prints; the same calls
serve Python users and the benchmarks.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from dlcc.controllers.law import FEEDBACK_LINEARIZATION
from dlcc.errors import DlccError
from dlcc.integrator import METHOD_LABELS
from dlcc.log.writer import LOG_STEP_S, LogStatus, RunLog
from dlcc.problem import Problem
from dlcc.report import result_dict, write_result
from dlcc.simulation import SimulationResult, integration_method, integration_tolerances
from dlcc.study import EXACT_SEARCH_PREFIX, RunLabel, StudyResult, run_study


def log_settings(problem: Problem, elements: int | None = None, cutoff_hz: float | None = None) -> dict:
    """The integrator and model settings a run log records (and replay rebuilds the model from)."""
    sim = problem.case.simulation
    closed = integration_method(problem.case, arm=problem.arm)  # "method": the setting, replay resolves it alike
    rtol, atol = integration_tolerances(problem.case, closed)  # the closed loop's; "*_setting": the case's
    paper_law = integration_method(problem.case, law_kind=FEEDBACK_LINEARIZATION, arm=problem.arm)  # its table's
    return {"integrator": METHOD_LABELS[closed], "method": sim.method, "closed_loop_method": closed,
            "paper_law_method": paper_law, "rtol": rtol,
            "atol": atol, "rtol_setting": "default" if sim.rtol is None else sim.rtol,
            "atol_setting": "default" if sim.atol is None else sim.atol, "output_step_s": sim.output_step_s,
            "divergence_deflection_fraction": sim.divergence_deflection_fraction,
            "n_elements_override": elements, "n_elements": [s.n_elements for s in problem.arm.links],
            "component_cutoff_hz_override": cutoff_hz,
            "component_modes": [s.component_modes for s in problem.arm.links]}


def open_run_log(problem: Problem, path: Path, elements: int | None = None, cutoff_hz: float | None = None,
                 log_step_s: float | None = None) -> RunLog:
    """The MCAP log of one analytic study at ``path`` (``elements`` and ``cutoff_hz``: the overrides in force)."""
    if log_step_s is not None and not 0.0 <= log_step_s < float("inf"):
        raise DlccError(f"--log-step must be 0 or a positive time in seconds, got {log_step_s}")
    duration_s = problem.case.path.duration_s
    if log_step_s is not None and log_step_s > duration_s / 2:
        raise DlccError(f"--log-step {log_step_s:g} s would log at most two samples of the path (path.duration_s = "
                        f"{duration_s:g} s); give a step of at most {duration_s / 2:g} s, or 0 for every sample")
    return RunLog(path, "analytic", problem.name, problem.case_text, problem.arm,
                  log_settings(problem, elements, cutoff_hz), LOG_STEP_S if log_step_s is None else log_step_s)


def study_with_log(
    problem: Problem,
    log: RunLog | None,
    exact: bool = True,
    log_search: bool = False,
    on_simulation: Callable[[str, SimulationResult], None] | None = None,
    result_dir: Path | None = None,
) -> StudyResult:
    """Run the DLCC study of ``problem`` with every run written to ``log`` as it finishes.

    The log is closed as the study ends: ``completed`` with the study's summary, or ``interrupted``
    (Ctrl-C) or ``failed`` with the error (:meth:`dlcc.log.writer.RunLog.__exit__`); it finishes
    writing in the background (:meth:`~dlcc.log.writer.RunLog.wait` before reading it).

    Parameters
    ----------
    problem : Problem
    log : RunLog or None
        Where the runs go (None: no log).
    exact : bool
        Also search the exact DLCC.
    log_search : bool
        Also log the exact search's intermediate runs (``exact_search_N``).
    on_simulation : callable, optional
        Called as ``on_simulation(label, result)`` after every simulation (progress).
    result_dir : Path, optional
        Write ``result.json`` (:func:`dlcc.report.write_result`) into this folder, whole or not at all.
    """
    def progress(label: str, run: SimulationResult) -> None:
        if on_simulation is not None:
            on_simulation(label, run)
        if log is not None and (log_search or not label.startswith(EXACT_SEARCH_PREFIX)):
            log.add_run(label, run)

    if log is None:
        study = run_study(problem, exact=exact, on_simulation=progress)
    else:
        with log:  # closed as failed or interrupted if the study raises
            study = run_study(problem, exact=exact, on_simulation=progress)
            if RunLabel.EXACT_DLCC in study.runs:
                log.add_run(RunLabel.EXACT_DLCC, study.runs[RunLabel.EXACT_DLCC])
            log.add_coefficients(study.coefficients)
            log.close(LogStatus.COMPLETED, summary=result_dict(study), wait=False)
    if result_dir is not None:
        write_result(study, result_dir)
    return study
