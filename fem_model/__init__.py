"""Finite-element + Lagrange model of a planar flexible-link arm on a moving base."""

from fem_model.arm import ArmModel, LinkSpec, build_arm, with_payload
from fem_model.dynamics import evaluate, mass_matrix

__all__ = ["ArmModel", "LinkSpec", "build_arm", "with_payload", "evaluate", "mass_matrix"]
