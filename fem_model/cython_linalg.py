"""SciPy's Cython BLAS and LAPACK modules, loaded without the rest of ``scipy.linalg``.

numba's linear algebra (``np.linalg`` in a kernel) and :mod:`dlcc.lapack` take BLAS and LAPACK from the addresses
that ``scipy.linalg.cython_blas`` and ``scipy.linalg.cython_lapack`` export; numba imports both when it loads its
implementations, before the first kernel runs. Imported the usual way, each first imports the package
``scipy.linalg``: 0.17–0.21 s on the development machine, most of it SciPy's array-API layer importing the whole of
NumPy (``numpy.f2py`` and ``numpy.testing`` included). That is about 7 % of a whole ``dlcc run``, which needs nothing
else of SciPy. :func:`preload` loads the two extension modules from their own files instead (5–8 ms) and registers
them under their full names, where every later import of them (numba's, Cython's, Python's) finds them.

Only one thing differs from a normal import: if ``scipy.linalg`` is imported afterwards, the package has no
attributes ``cython_blas`` and ``cython_lapack`` until :func:`preload` binds them again; ``import
scipy.linalg.cython_lapack``, ``from scipy.linalg import cython_lapack`` and ``importlib.import_module`` all work, as
does all of ``scipy.linalg``. Where SciPy's files are not where this expects them, or a module fails to load from
its file, it is not preloaded and its import happens the usual way.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import sys

#: The modules preloaded, by their name inside ``scipy.linalg``.
MODULES = ("cython_blas", "cython_lapack")


def preload() -> tuple[str, ...]:
    """Load :data:`MODULES` from SciPy's files unless already imported; bind them to ``scipy.linalg`` if it is.

    Returns
    -------
    tuple of str
        The full names of the modules loaded by this call (empty where all were imported already, or where SciPy's
        layout is not the expected one).
    """
    import scipy  # the top-level package alone: about 10 ms

    linalg = sys.modules.get("scipy.linalg")
    loaded = []
    for name in MODULES:
        full = f"scipy.linalg.{name}"
        if full not in sys.modules:
            if linalg is not None:  # the package is imported: import the module its own way
                continue
            spec = importlib.machinery.PathFinder.find_spec(full, [os.path.join(p, "linalg") for p in scipy.__path__])
            if spec is None or not isinstance(spec.loader, importlib.machinery.ExtensionFileLoader):
                continue
            module = importlib.util.module_from_spec(spec)
            sys.modules[full] = module
            try:
                spec.loader.exec_module(module)
            except BaseException as exc:  # a build this does not know: leave the import to Python
                del sys.modules[full]
                if not isinstance(exc, Exception):
                    raise
                continue
            loaded.append(full)
        if linalg is not None and not hasattr(linalg, name):
            setattr(linalg, name, sys.modules[full])
    return tuple(loaded)
