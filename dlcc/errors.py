"""The application's errors, under the package's one tree (:mod:`fem_model.errors`, re-exported here)."""

from __future__ import annotations

from fem_model.errors import DlccError, ModelError, SingularConfigurationError, UnreachablePathError

__all__ = ["CaseFileError", "DlccError", "IntegrationError", "ModelError", "OutputError", "SimulationDivergedError",
           "SingularConfigurationError", "UnreachablePathError"]


class CaseFileError(DlccError):
    """A case file is missing, unreadable, or has a missing or invalid field."""


class SimulationDivergedError(DlccError):
    """A simulation blew up or left the model's range of validity."""


class IntegrationError(DlccError):
    """The chosen integrator cannot integrate a run: a property of the numerical method, not of the arm (so never
    scored as an infeasible payload)."""


class OutputError(DlccError):
    """A file a command writes (a run log, a figure) could not be written: the file and the system's reason."""
