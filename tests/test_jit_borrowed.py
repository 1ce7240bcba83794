"""lvsim.model.jit.borrowed: a view without reference counts that reads and writes the array."""

import numpy as np

from lvsim.model.jit import borrowed, keep_alive, njit


@njit(cache=False)
def _scale_rows_through_views(a, factor):
    """Scale each row of ``a`` through a borrowed view of it; return the views' sum."""
    view = borrowed(a)
    total = 0.0
    for k in range(view.shape[0]):
        row = view[k]
        for j in range(row.shape[0]):
            row[j] *= factor
            total += row[j]
    return total


@njit(cache=False)
def _scratch_through_a_borrowed_view(n):
    """A scratch array used through its borrowed view while its owner is held."""
    owners = (np.zeros(n),)
    scratch = borrowed(owners[0])
    for j in range(n):
        scratch[j] = j
    total = scratch.sum()
    keep_alive(owners)
    return total


def test_a_borrowed_view_reads_and_writes_the_array():
    a = np.arange(12.0).reshape(3, 4)
    expected = 2.0 * a
    total = _scale_rows_through_views(a, 2.0)
    np.testing.assert_array_equal(a, expected)  # the writes went through
    assert total == expected.sum()
    # a strided argument: the view keeps its strides
    b = np.arange(24.0).reshape(4, 6)[:, ::2]
    expected_b = 3.0 * b
    _scale_rows_through_views(b, 3.0)
    np.testing.assert_array_equal(b, expected_b)


def test_a_borrowed_scratch_array_holds_its_values():
    assert _scratch_through_a_borrowed_view(1000) == 999 * 1000 / 2
