"""The column-at-a-time reductions of sampled (k, N) arrays are numpy's axis reductions, NaNs included."""

from __future__ import annotations

import numpy as np
import pytest

from dlcc.columns import column_max, row_max, row_min, rows_all


@pytest.mark.parametrize("shape", [(20001, 2), (5, 1), (7, 3)])
def test_column_reductions_are_numpys_to_the_bit(shape):
    a = np.random.default_rng(1).standard_normal(shape)
    a[shape[0] // 2, 0] = np.nan  # propagates as in numpy's reductions
    a[1, -1] = -np.inf
    np.testing.assert_array_equal(column_max(a), a.max(axis=0))
    np.testing.assert_array_equal(row_min(a), a.min(axis=1))
    np.testing.assert_array_equal(row_max(a), a.max(axis=1))
    b = a <= 0.5
    np.testing.assert_array_equal(rows_all(b), np.all(b, axis=1))
    out = row_min(a)
    out[:] = 0.0  # a new array, never a view of the input (one column included)
    assert np.isnan(a[shape[0] // 2, 0])
