"""Reductions of sampled arrays of shape (k, N) along either axis, one column at a time.

A run's torques, usages and bounds have k output samples (20,001 on a 10 s path) and one column per joint (N = 2).
numpy (2.4) reduces such a C-ordered array with an inner loop over its N columns whichever axis it reduces, which
costs about 14 ns a sample: ``a.max(axis=0)`` takes 0.71 ms at k = 20,001 against 0.02 ms for the two columns one
at a time, ``a.min(axis=1)`` 0.85 ms against 0.014 ms for ``np.minimum`` of the columns, and ``np.all(b, axis=1)``
0.44 ms against 0.023 ms (measured here). In case 3's reading search these reductions were 5 s of its 131 s on one
core (``dlcc.capacity.verify`` alone 3.7 s). The values are the same: a maximum or minimum is exact, and a NaN
propagates alike.
"""

from __future__ import annotations

import numpy as np


def column_max(a: np.ndarray) -> np.ndarray:
    """``a.max(axis=0)`` of a (k, N) array: the largest value of each column, shape (N,)."""
    return np.array([a[:, j].max() for j in range(a.shape[1])])


def row_min(a: np.ndarray) -> np.ndarray:
    """``a.min(axis=1)`` of a (k, N) array: the smallest value of each row, shape (k,)."""
    return _across_columns(np.minimum, a)


def row_max(a: np.ndarray) -> np.ndarray:
    """``a.max(axis=1)`` of a (k, N) array: the largest value of each row, shape (k,)."""
    return _across_columns(np.maximum, a)


def rows_all(b: np.ndarray) -> np.ndarray:
    """``np.all(b, axis=1)`` of a (k, N) boolean array, shape (k,)."""
    return _across_columns(np.logical_and, b)


def _across_columns(ufunc: np.ufunc, a: np.ndarray) -> np.ndarray:
    """``ufunc`` folded over the columns of a (k, N) array into a new array of shape (k,)."""
    out = a[:, 0].copy()
    for j in range(1, a.shape[1]):
        ufunc(out, a[:, j], out=out)
    return out
