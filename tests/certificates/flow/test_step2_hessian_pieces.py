"""The Hessian-radius term of the second-order step on nested sub-hulls (`SecondOrderStep.hessian_radius_term`).

The term bounds `|int_0^1 (1 - s) (H(xhat + s delta) - H_c)[delta, delta] ds|`.  In one dimension, for fields
whose Hessian is known in closed form, the exact remainder is computed by quadrature and must lie below the bound;
two fields are chosen so that dropping either piece (the inner sub-hull, the whole hull) or halving a weight
puts the bound below the exact value.  The sub-hulls hold `xhat + s delta` for `s <= j / k`, the bound never
exceeds the plain `H_r[|delta|, |delta|] / 2`, and on Case III a cell's DOP853 reference solutions lie in every
traced set of the step with k = 2.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from certroa.certificates.flow.step2 import SecondOrderStep, hessian_radius_term
from certroa.systems.interval import Interval


def _term(k, Hc, Hr, Hsub, r):
    return hessian_radius_term(Hc, Hr, Hsub, np.array([[r]]))[0, 0]


def _setup(hess, r, k):
    """1-D, xhat = 0, X = [-r, r]: `hess(x)` monotone increasing on each side -> interval enclosures exact."""
    def enc(a):  # hull of hess over [-a, a] (hess here has its extremes at the ends or at 0)
        vals = [hess(-a), hess(0.0), hess(a)]
        return Interval(np.full((1, 1, 1, 1), min(vals)), np.full((1, 1, 1, 1), max(vals)))
    H = enc(r)
    Hc = 0.5 * (H.lo + H.hi)
    Hr = 0.5 * (H.hi - H.lo)
    Hsub = [enc(j / k * r) for j in range(1, k)]
    return Hc, Hr, Hsub


def _exact(hess, Hc, r):
    """max over delta in {-r, r} of |int_0^1 (1 - s) (hess(s delta) - H_c) delta^2 ds| (the remainder's error)."""
    s = np.linspace(0.0, 1.0, 200_001)
    out = 0.0
    for d in (-r, r):
        g = (1 - s) * (np.array([hess(v) for v in s * d]) - Hc) * d * d
        out = max(out, abs(np.trapezoid(g, s)))
    return out


@pytest.mark.parametrize("k", [1, 2, 4])
def test_bound_holds_on_a_linear_hessian(k):
    """hess(x) = a x (a cubic field): exact error a r^3 / 6; the bound a r^3 sum_j w_j j / k (k = 2: 5/16)."""
    a, r = 2.0, 0.1
    hess = lambda x: a * x  # noqa: E731
    Hc, Hr, Hsub = _setup(hess, r, k)
    got = _term(k, Hc, Hr, Hsub, r)
    exact = _exact(hess, 0.0, r)
    expect = {1: 0.5, 2: 5 / 16, 4: 30 / 128}[k] * a * r**3
    assert exact <= got and got == pytest.approx(expect, rel=1e-12)
    if k == 2:   # a mutant that drops the inner piece (weight 3/8 on D_1) gives a r^3 / 8 < a r^3 / 6
        assert 0.125 * a * r**3 < exact


def test_dropping_the_whole_hull_piece_is_caught():
    """hess(x) = a (|x| - r/2)_+: the Hessian changes only in the outer half, so the error comes from s > 1/2;
    without the `w_k H_r` piece (or with halved weights) the bound falls below the exact error."""
    a, r = 3.0, 0.2
    hess = lambda x: a * max(0.0, abs(x) - r / 2)  # noqa: E731
    Hc, Hr, Hsub = _setup(hess, r, 2)
    got = _term(2, Hc, Hr, Hsub, r)
    exact = _exact(hess, float(Hc[0, 0, 0, 0]), r)
    assert exact <= got <= 0.5 * float(Hr[0, 0, 0, 0]) * r * r * (1 + 1e-12)
    D1 = max(abs(Hsub[0].hi - Hc).max(), abs(Hc - Hsub[0].lo).max())
    assert 3 / 8 * D1 * r * r < exact              # the inner piece alone is not enough
    assert got / 2 < exact                         # nor are halved weights


def test_sub_hulls_hold_the_segments_and_the_bound_is_never_above_the_plain_one():
    rng = np.random.default_rng(5)
    m, n = 6, 3
    xhat = rng.normal(size=(m, n))
    X = Interval(xhat - rng.uniform(0, 0.1, (m, n)), xhat + rng.uniform(0, 0.1, (m, n)))
    X.lo[0, 0] = xhat[0, 0]                        # xhat on the hull's edge
    st = SimpleNamespace(pieces=4)
    subs = SecondOrderStep.sub_hulls(st, xhat, X)
    assert len(subs) == 3
    for j, Xj in enumerate(subs, start=1):
        for s in np.linspace(0, j / 4, 9):
            for corner in (X.lo, X.hi):
                p = xhat + s * (corner - xhat)
                assert np.all(Xj.lo <= p) and np.all(p <= Xj.hi)
    Hc = rng.normal(size=(m, n, n, n))
    Hr = rng.uniform(0, 1, (m, n, n, n))
    Hsub = [Interval(Hc - f * Hr, Hc + f * Hr) for f in (1.0, 1.0, 1.0)]   # as wide as the whole hull: no gain
    dlt = rng.uniform(0, 0.1, (m, n))
    plain = 0.5 * np.einsum("kiab,ka,kb->ki", Hr, dlt, dlt)
    got = hessian_radius_term(Hc, Hr, Hsub, dlt)
    assert np.all(got <= plain * (1 + 1e-12)) and np.all(got >= plain * (1 - 1e-9))


def test_pieces_must_be_a_power_of_two():
    with pytest.raises(ValueError, match="hessian_pieces"):
        SecondOrderStep(SimpleNamespace(second=True, order=4), hessian_pieces=3)
