"""Finite-element + Lagrange model of a planar flexible-link arm on a moving base."""

from fem_model.cython_linalg import preload as _preload_cython_linalg
from fem_model.kernel_cache import install as _install_kernel_cache

_install_kernel_cache()  # before the first @njit(cache=True): see fem_model.kernel_cache
_preload_cython_linalg()  # numba's BLAS and LAPACK without importing scipy.linalg: see fem_model.cython_linalg

from fem_model.arm import ArmModel, LinkSpec, build_arm, with_payload  # noqa: E402
from fem_model.dynamics import evaluate, mass_matrix  # noqa: E402

__all__ = ["ArmModel", "LinkSpec", "build_arm", "with_payload", "evaluate", "mass_matrix"]
