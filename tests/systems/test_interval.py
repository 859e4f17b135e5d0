"""Interval arithmetic encloses the exact range of every operation (property-based)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from certroa.systems.interval import Interval

finite = st.floats(-20, 20, allow_nan=False)


def _pts(a, b, k=64):
    lo, hi = min(a, b), max(a, b)
    return lo, hi, np.linspace(lo, hi, k)


@settings(max_examples=300, deadline=None)
@given(finite, finite, finite, finite)
def test_binary_ops_enclose(a, b, c, d):
    lo1, hi1, x = _pts(a, b)
    lo2, hi2, y = _pts(c, d)
    I1, I2 = Interval(lo1, hi1), Interval(lo2, hi2)
    X, Y = np.meshgrid(x, y)
    for I, vals in ((I1 + I2, X + Y), (I1 - I2, X - Y), (I1 * I2, X * Y)):
        assert I.lo <= vals.min() and I.hi >= vals.max()
    if not (lo2 <= 0 <= hi2):
        q = I1 / I2
        assert q.lo <= (X / Y).min() and q.hi >= (X / Y).max()


@settings(max_examples=300, deadline=None)
@given(finite, finite)
def test_unary_ops_enclose(a, b):
    lo, hi, x = _pts(a, b, 2001)
    I = Interval(lo, hi)
    for J, vals in ((I.sin(), np.sin(x)), (I.cos(), np.cos(x)), (I.sq(), x * x), (I.tanh(), np.tanh(x)),
                    (I.exp(), np.exp(x)), (I.fabs(), np.abs(x)), (I.atan(), np.arctan(x)), (I.powi(3), x**3)):
        assert J.lo <= vals.min() and J.hi >= vals.max()


def test_sin_reaches_its_extrema_inside():
    I = Interval(np.array([1.0, 4.0, -0.1]), np.array([2.0, 5.0, 0.1])).sin()
    assert I.hi[0] == 1.0 and I.lo[1] == -1.0
    assert I.lo[2] < -0.0998 and I.hi[2] > 0.0998 and I.hi[2] < 0.1


def test_division_by_an_interval_containing_zero_is_unbounded():
    q = Interval(1.0, 2.0) / Interval(-1.0, 1.0)
    assert q.lo == -np.inf and q.hi == np.inf
