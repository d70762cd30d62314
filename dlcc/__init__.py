"""Dynamic load carrying capacity (DLCC) of flexible-link arms on a moving base under closed-loop control.

The Python API is the command line's engine. A case file becomes a problem, a problem a study::

    import dlcc

    case, text = dlcc.load_case("case1")             # a shipped name or a path to a .toml file
    problem = dlcc.build_problem(case, text)          # the model (immutable), the reference, the motors
    run = dlcc.simulate(problem, payload_kg=0.5)      # one closed-loop run: a SimulationResult
    study = dlcc.run_study(problem)                   # the paper's method and the exact DLCC: a StudyResult
    print(study.coefficients.dlcc_additional_kg, study.exact.payload_kg)

Names are imported on first use, so ``import dlcc`` stays cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Public name → module that defines it.
_API = {
    "load_case": "dlcc.case",
    "parse_case": "dlcc.case",
    "with_controller": "dlcc.case",
    "Case": "dlcc.case",
    "build_problem": "dlcc.problem",
    "Problem": "dlcc.problem",
    "simulate": "dlcc.simulation",
    "simulate_batch": "dlcc.simulation",
    "SimulationResult": "dlcc.simulation",
    "run_study": "dlcc.study",
    "StudyResult": "dlcc.study",
    "exact_capacity": "dlcc.capacity",
    "ExactCapacity": "dlcc.capacity",
    "LoadCoefficients": "dlcc.coefficients",
    "Verification": "dlcc.capacity",
    "verify": "dlcc.capacity",
    "compare": "dlcc.comparison",
    "result_dict": "dlcc.report",
    "RunLog": "dlcc.log.writer",
    "read_log": "dlcc.log.reader",
    "DlccError": "dlcc.errors",
    "CaseFileError": "dlcc.errors",
    "ModelError": "dlcc.errors",
    "SimulationDivergedError": "dlcc.errors",
    "IntegrationError": "dlcc.errors",
    "OutputError": "dlcc.errors",
    "arm_modes": "dlcc.frequencies",
    "ArmModes": "dlcc.frequencies",
}

__all__ = [
    "__version__",
    "ArmModes",
    "Case",
    "CaseFileError",
    "DlccError",
    "ExactCapacity",
    "IntegrationError",
    "LoadCoefficients",
    "ModelError",
    "OutputError",
    "Problem",
    "RunLog",
    "SimulationDivergedError",
    "SimulationResult",
    "StudyResult",
    "Verification",
    "arm_modes",
    "build_problem",
    "compare",
    "exact_capacity",
    "load_case",
    "parse_case",
    "read_log",
    "result_dict",
    "run_study",
    "simulate",
    "simulate_batch",
    "verify",
    "with_controller",
]


def __getattr__(name: str) -> Any:
    """Import a public name on first use (PEP 562)."""
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'dlcc' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


if TYPE_CHECKING:  # for type checkers and editors: the same names, imported eagerly
    from dlcc.capacity import ExactCapacity, Verification, exact_capacity, verify
    from dlcc.case import Case, load_case, parse_case, with_controller
    from dlcc.coefficients import LoadCoefficients
    from dlcc.comparison import compare
    from dlcc.errors import CaseFileError, DlccError, IntegrationError, ModelError, OutputError, SimulationDivergedError
    from dlcc.frequencies import ArmModes, arm_modes
    from dlcc.log.reader import read_log
    from dlcc.log.writer import RunLog
    from dlcc.problem import Problem, build_problem
    from dlcc.report import result_dict
    from dlcc.simulation import SimulationResult, simulate, simulate_batch
    from dlcc.study import StudyResult, run_study
