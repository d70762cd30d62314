"""numba's on-disk cache, invalidated when *any* kernel source file changes.

numba keys a cached function on its own source file only: ``integrate`` in ``dlcc/integrator.py``
inlines ``system_step`` from ``dlcc/control.py``, so after an edit of ``control.py`` (a ``git pull``
on an editable install) the cached ``integrate`` silently kept the old control law. Measured here
once: a changed controller gave the previous controller's tip deviation to 16 digits until the
``__pycache__/*.nbi`` files were deleted.

:func:`install` puts two cache locators in front of numba's own: for functions defined in this
package's kernel files (:data:`KERNEL_FILES`) they behave as numba's in-tree and user-wide locators
but stamp the cache with the modification time and size of *all* kernel files, so any change to
one recompiles every kernel once. It uses numba's cache-locator extension point
(``numba.core.caching.CacheImpl._locator_classes``, the list numba itself iterates; numba is
pinned below 0.70 in ``pyproject.toml``). It must run before the first ``@njit(cache=True)``
decorator, which is why ``fem_model/__init__.py`` calls it first. (``NUMBA_CACHE_LOCATOR_CLASSES``, if set,
replaces numba's list and bypasses this.)
"""

from __future__ import annotations

import os
from pathlib import Path

from numba.core.caching import CacheImpl, InTreeCacheLocator, UserProvidedCacheLocator, UserWideCacheLocator

_ROOT = Path(__file__).resolve().parent.parent

#: Every source file whose code or module-level constants the compiled kernels use (a test checks that every
#: file with an ``@njit`` is listed, and every module of the package that one of them imports).
KERNEL_FILES = tuple(_ROOT / p for p in ("fem_model/dynamics.py", "dlcc/control.py", "dlcc/integrator.py",
                                         "dlcc/interpolation.py", "dlcc/dop853_tableau.py",
                                         "dlcc/dopri5_tableau.py", "dlcc/controllers/law.py",
                                         "dlcc/exponential.py", "dlcc/lapack.py", "dlcc/rate_kinds.py"))


def package_stamp(files: tuple[Path, ...] = KERNEL_FILES) -> tuple:
    """(path, mtime, size) of every kernel file that exists: the cache's freshness stamp."""
    out = []
    for f in files:
        if f.is_file():
            st = os.stat(f)
            out.append((f.name, st.st_mtime, st.st_size))
    return tuple(out)


def _is_kernel_file(py_file: str) -> bool:
    try:
        return Path(py_file).resolve() in KERNEL_FILES
    except OSError:
        return False


class _PackageStamp:
    def get_source_stamp(self):
        return package_stamp()

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _is_kernel_file(py_file):
            return None
        return super().from_function(py_func, py_file)


class PackageUserProvidedCacheLocator(_PackageStamp, UserProvidedCacheLocator):
    """numba's ``NUMBA_CACHE_DIR`` locator, stamped with every kernel file."""


class PackageInTreeCacheLocator(_PackageStamp, InTreeCacheLocator):
    """numba's ``__pycache__`` locator, stamped with every kernel file."""


class PackageUserWideCacheLocator(_PackageStamp, UserWideCacheLocator):
    """numba's user-wide locator (read-only installs), stamped with every kernel file."""


def install() -> None:
    """Put the package's locators first in numba's list, in numba's own order (idempotent)."""
    classes = CacheImpl._locator_classes
    for cls in (PackageUserWideCacheLocator, PackageInTreeCacheLocator, PackageUserProvidedCacheLocator):
        if cls not in classes:
            classes.insert(0, cls)


def is_compiled(dispatcher) -> bool:
    """Whether ``dispatcher`` (an ``@njit(cache=True)`` function) has a current compiled version on disk.

    False on a fresh install or after a kernel file changed: the next call compiles (tens of seconds).
    Reads numba's index of the function, as numba's own loader does.
    """
    try:
        return bool(dispatcher._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - a missing, truncated or foreign index all mean "will compile"
        return False
