"""The short-row helpers give numpy's results (they exist for speed only)."""

import numpy as np
import pytest

from orthorobots.robot._rows import (
    row_argmax,
    row_count,
    row_max,
    row_nanmax,
    row_nanmin,
    sort_rows,
    valid_first,
    wrap_angle,
)


@pytest.fixture(params=[3000, 20])  # the column loops and, below FEW rows, numpy itself
def rows(request):
    rng = np.random.default_rng(51)
    a = rng.uniform(-10, 10, (request.param, 4))
    a[rng.random(a.shape) < 0.3] = np.nan
    a[:5] = np.nan  # whole rows of NaN
    a[5:10, 1] = a[5:10, 2]  # ties
    return a


def test_wrap_angle(rows):
    expected = np.mod(rows + np.pi, 2 * np.pi) - np.pi
    got = wrap_angle(rows)
    assert np.array_equal(np.isnan(got), np.isnan(expected))
    ok = ~np.isnan(expected)
    assert np.allclose(got[ok], expected[ok], rtol=0, atol=1e-12)
    assert np.all((got[ok] >= -np.pi) & (got[ok] < np.pi))


def test_reductions(rows):
    filled = np.where(np.isnan(rows), 0.0, rows)
    assert np.array_equal(row_max(filled), filled.max(axis=1))
    assert np.array_equal(row_argmax(filled), np.argmax(filled, axis=1))
    with np.errstate(all="ignore"), pytest.warns(RuntimeWarning):
        expected_max, expected_min = np.nanmax(rows, axis=1), np.nanmin(rows, axis=1)
    assert np.array_equal(row_nanmax(rows), expected_max, equal_nan=True)
    assert np.array_equal(row_nanmin(rows), expected_min, equal_nan=True)
    mask = np.isfinite(rows)
    assert np.array_equal(row_count(mask), mask.sum(axis=1))


def test_sort_rows(rows):
    """The values sorted as np.sort does, and carried arrays moved with them: the column each entry came from is a
    permutation of the row that puts its values in sorted order."""
    index = np.broadcast_to(np.arange(4.0), rows.shape)
    got, came_from = sort_rows(rows, index)
    assert np.array_equal(got, np.sort(rows, axis=1), equal_nan=True)
    assert np.array_equal(np.sort(came_from, axis=1), index)
    source = np.take_along_axis(rows, came_from.astype(int), axis=1)
    assert np.array_equal(source, got, equal_nan=True)


def test_valid_first(rows):
    valid = np.isfinite(rows) & (np.nan_to_num(rows) > -5)
    other = np.arange(rows.size, dtype=float).reshape(rows.shape)
    order = np.argsort(~valid, axis=1, kind="stable")
    for got, a in zip(valid_first(valid, rows, other), (rows, other), strict=True):
        expected = np.take_along_axis(np.where(valid, a, np.nan), order, axis=1)
        assert np.array_equal(got, expected, equal_nan=True)
