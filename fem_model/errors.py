"""Errors meant for people: each names the field, the value or the time at fault."""

from __future__ import annotations


class DlccError(Exception):
    """Base of every error the package reports to a user (printed without a traceback)."""


class CaseFileError(DlccError):
    """A case file is missing, unreadable, or has a missing or invalid field."""


class UnreachablePathError(DlccError):
    """The desired end-effector point is out of the arm's reach at some time."""


class SingularConfigurationError(DlccError):
    """The rigid-arm Jacobian is singular on the desired path (elbow stretched or folded)."""


class SimulationDivergedError(DlccError):
    """A simulation blew up or left the model's range of validity."""
