"""``borrowed`` views: the same data, shape and strides as the array, written through in place."""

import numpy as np
from numba import njit

from coopsteer._jit import borrowed


@njit
def fill_through_view(a):
    """Write i + 10 j at each [i, j] of ``a`` through its borrowed view; return the view's shape."""
    b = borrowed(a)
    for i in range(b.shape[0]):
        for j in range(b.shape[1]):
            b[i, j] = i + 10 * j
    return b.shape, b.strides


def test_writes_through_a_borrowed_view_land_in_the_array():
    base = np.zeros((7, 9))
    view = base[1::2, ::3]  # not contiguous: strides must be carried over
    shape, strides = fill_through_view(view)
    assert shape == view.shape
    assert strides == view.strides
    expected = np.add.outer(np.arange(view.shape[0]), 10 * np.arange(view.shape[1])).astype(float)
    np.testing.assert_array_equal(view, expected)
    untouched = np.ones(base.shape, bool)
    untouched[1::2, ::3] = False
    assert not base[untouched].any()


def test_a_record_array_keeps_its_fields():
    rows = np.zeros(4, dtype=[("a", "f8"), ("b", "i4")])

    @njit
    def set_fields(r):
        v = borrowed(r)
        for i in range(v.shape[0]):
            v[i].a = 0.5 * i
            v[i].b = 3 * i

    set_fields(rows)
    np.testing.assert_array_equal(rows["a"], [0.0, 0.5, 1.0, 1.5])
    np.testing.assert_array_equal(rows["b"], [0, 3, 6, 9])
