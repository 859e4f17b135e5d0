"""The faster kernels of the neural cell bounds (session 10) against exact references.

`affine._span` (the sum of `|g_i| w_i` over the last axis), `affine._times` (`W u` as a batched matrix product)
and `bounds.tanh_dd` (float64 ends plus a pad, no interval products) run on every verifier cell; each must still
bound the exact quantity, and none may be looser than the documented round-off allows.
"""

from fractions import Fraction as Fr

import mpmath as mp
import numpy as np
import pytest

from certroa.certificates.neural import affine as af
from certroa.certificates.neural import bounds as nb
from certroa.systems.interval import Interval


@pytest.mark.parametrize("shape", [(7, 1), (7, 4), (5, 3, 6), (4, 16, 8), (3, 2, 4, 4), (2, 3, 12)])
def test_span_is_at_least_the_exact_sum_and_within_its_growth_factor(shape):
    g = np.random.default_rng(sum(shape))
    G = g.standard_normal(shape) * np.exp(g.uniform(-20, 20, shape))  # magnitudes over 17 decades
    w = g.uniform(0.0, 1.0, (shape[0], shape[-1]))
    got = af._span(G, w)
    assert got.shape == shape[:-1]
    wb = w.reshape((shape[0],) + (1,) * (len(shape) - 2) + (shape[-1],))
    for idx in np.ndindex(*shape[:-1]):
        exact = sum(abs(Fr(float(a))) * Fr(float(b)) for a, b in zip(G[idx], wb[(idx[0],) + (0,) * (len(shape) - 2)],
                                                                        strict=True))
        assert Fr(float(got[idx])) >= exact, idx
        assert Fr(float(got[idx])) <= exact * Fr(1 + 2e-13) + Fr(1e-300), idx


def test_span_is_the_plain_sum_bit_for_bit_for_short_axes():
    """For n < 8 the coordinate loop adds in numpy's order: the verdicts do not move by one ulp."""
    g = np.random.default_rng(3)
    for n in range(1, 8):
        G, w = g.standard_normal((50, 16, n)), g.uniform(0, 1, (50, n))
        assert np.array_equal(af._span(G, w), np.sum(np.abs(G) * w[:, None, :], axis=-1) * af._GROW)


@pytest.mark.parametrize("shape", [(6, 5), (6, 5, 4), (6, 5, 4, 4)])
def test_times_is_the_exact_product_up_to_its_round_off_term(shape):
    g = np.random.default_rng(len(shape))
    W, X = g.standard_normal((3, shape[1])), g.standard_normal(shape)
    got = af._times(W, X)
    assert got.shape == (shape[0], 3) + shape[2:]
    k = shape[1]
    for m in range(shape[0]):
        for o in range(3):
            for rest in np.ndindex(*shape[2:]):
                exact = sum(Fr(float(W[o, j])) * Fr(float(X[(m, j) + rest])) for j in range(k))
                mag = sum(abs(Fr(float(W[o, j])) * Fr(float(X[(m, j) + rest]))) for j in range(k))
                # linear() adds (k + 8) eps_mach of the magnitudes: the product must be within that
                assert abs(Fr(float(got[(m, o) + rest])) - exact) <= Fr((k + 8) * np.finfo(float).eps) * mag


def _q_range(lo, hi):
    """Exact range of q(t) = 2 t^3 - 2 t on [lo, hi] at 40 digits (ends and the critical points +-1/sqrt3)."""
    with mp.workdps(40):
        pts = [mp.mpf(float(lo)), mp.mpf(float(hi))]
        tc = 1 / mp.sqrt(3)
        pts += [p for p in (tc, -tc) if pts[0] <= p <= pts[1]]
        vals = [2 * p ** 3 - 2 * p for p in pts]
        return min(vals), max(vals)


def test_tanh_dd_encloses_the_exact_range_where_float_rounding_is_largest():
    """Ends whose float64 q is rounded (dense draws in [-1, 1]): the pad must cover every rounding, and stay
    within 1e-12 of the exact range (the peak itself is rounded up by 1e-12)."""
    g = np.random.default_rng(11)
    a, b = g.uniform(-1, 1, 400), g.uniform(-1, 1, 400)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    lo[:50] = hi[:50]  # point intervals: q at a single float
    got = nb.tanh_dd(Interval(lo, hi))
    with mp.workdps(40):
        for k in range(lo.size):
            qlo, qhi = _q_range(lo[k], hi[k])
            assert mp.mpf(float(got.lo[k])) <= qlo and qhi <= mp.mpf(float(got.hi[k])), k
            assert qlo - mp.mpf(float(got.lo[k])) <= 1e-12 and mp.mpf(float(got.hi[k])) - qhi <= 1e-12, k


def test_tanh_dd_pad_exceeds_the_float_error_of_its_ends():
    """The enclosure of a point interval holds the float64 value widened by the worst float error of
    `2 (v v v) - 2 v`, `8.01 eps (|v|^3 + |v|)`: a pad removed or below that bound fails here."""
    v = np.linspace(-1, 1, 2001)
    got = nb.tanh_dd(Interval(v, v))
    q = 2.0 * v ** 3 - 2.0 * v
    tc = 1 / np.sqrt(3)
    away = np.abs(np.abs(v) - tc) > 1e-6  # at the critical points the enclosure is the clipped peak
    eps = np.finfo(float).eps
    err = 8.01 * eps * (np.abs(v) ** 3 + np.abs(v))
    assert np.all(got.lo[away] <= q[away] - err[away]) and np.all(got.hi[away] >= q[away] + err[away])
