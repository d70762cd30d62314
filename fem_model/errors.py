"""The root of the package's errors, and the model's own: each names the field, the value or the time at fault.

One tree: :class:`DlccError` (a ``ValueError``: every one is a bad input or a state the model cannot
take) is the base of every error the package reports to a user, printed by the command line without a
traceback. The model's errors are here, at the bottom layer; the application's (case files,
simulations) in :mod:`dlcc.errors`.
"""

from __future__ import annotations


class DlccError(ValueError):
    """Base of every error the package reports to a user (printed without a traceback)."""


class ModelError(DlccError):
    """The arm cannot be put in the configuration asked for."""


class UnreachablePathError(ModelError):
    """The desired end-effector point is out of the arm's reach at some time."""


class SingularConfigurationError(ModelError):
    """The rigid-arm Jacobian is singular on the desired path (elbow stretched or folded)."""
