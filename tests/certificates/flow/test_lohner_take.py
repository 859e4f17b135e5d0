"""`LohnerSet.take` hands the rows of a cached enclosure of `Q[r0, r0] / 2` to the sets it takes (the entry tests
after `hull` then reuse it): the rows handed on equal, bit for bit, the enclosure computed afresh on the taken
sets, for index arrays and boolean masks; a set with a replaced Q or no cache computes its own."""

import numpy as np

from certroa.certificates.flow import LohnerSet
from certroa.certificates.flow import rigorous as rg


def _set(rng, m=40, n=3):
    lo = rng.uniform(-1.0, 1.0, (m, n))
    S = LohnerSet.from_boxes(lo, lo + rng.uniform(1e-4, 0.3, (m, n)))
    S.C = rng.normal(size=(m, n, n))
    S.Q = rng.normal(size=(m, n, n, n))
    S.r_lo, S.r_hi = -rng.uniform(0, 1e-3, (m, n)), rng.uniform(0, 1e-3, (m, n))
    return S


def test_taken_sets_reuse_the_rows_of_the_cached_quadratic_enclosure():
    rng = np.random.default_rng(5)
    S = _set(rng)
    full = S.q_midrad()
    for idx in (np.array([7, 3, 3, 39, 0]), rng.random(S.m) < 0.5, np.arange(S.m)):
        T = S.take(idx)
        assert T._q is not None and T._q[0] is T.Q                 # handed on, not recomputed
        fresh = rg.quadratic(T.Q, *T.r0_midrad())
        got = T.q_midrad()
        for a, b, c in zip(got, fresh, full, strict=True):
            assert np.array_equal(a, b) and np.array_equal(a, c[idx])
        np.testing.assert_array_equal(T.hull().lo, LohnerSet(*(getattr(T, f) for f in (
            "xhat", "C", "r0_lo", "r0_hi", "B", "r_lo", "r_hi", "Q"))).hull().lo)


def test_no_cache_is_handed_on_when_there_is_none_or_q_was_replaced():
    rng = np.random.default_rng(6)
    S = _set(rng)
    assert getattr(S.take([0, 1]), "_q", None) is None              # nothing computed yet: nothing handed on
    S.q_midrad()
    S.Q = S.Q * 2.0                                                 # a new Q: the cached rows are stale
    T = S.take([2, 5])
    assert getattr(T, "_q", None) is None
    np.testing.assert_array_equal(T.q_midrad()[1], rg.quadratic(T.Q, *T.r0_midrad())[1])
    S.Q = None
    assert S.take([1]).Q is None and S.take([1]).q_midrad()[0].tolist() == [[0.0, 0.0, 0.0]]
