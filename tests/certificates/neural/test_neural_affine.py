"""First-order Taylor models of the neural V (`affine.py`): never exceeded by samples, and a broken remainder
would be caught by the same check."""

from pathlib import Path

import numpy as np
import pytest

from certroa.certificates.neural import affine as af
from certroa.certificates.neural import bounds as nb
from certroa.certificates.neural.candidate import NeuralCandidate
from certroa.certificates.neural.network import LyapunovNet
from certroa.regions import QuadraticSublevel


def _net(n, widths=(16, 16), seed=3):
    return LyapunovNet(n, widths, seed=seed).arrays()


def _boxes(rng, m, n, half, spread=0.6):
    c = rng.uniform(-spread, spread, (m, n))
    w = rng.uniform(0.2, 1.0, (m, n)) * half
    return c - w, c + w


def _samples(rng, lo, hi, k):
    """k uniform states of the box plus its corners (where the extremes of near-linear functions are)."""
    n = lo.size
    X = rng.uniform(lo, hi, (k, n))
    corners = np.stack(np.meshgrid(*[[0, 1]] * n, indexing="ij"), -1).reshape(-1, n)
    return np.vstack([X, lo + corners * (hi - lo)])


@pytest.mark.parametrize("name,half", [("case1", 0.3), ("case2", 0.08), ("case2", 0.01), ("case3", 0.05)])
def test_affine_bounds_never_exceeded_by_samples(cases, name, half, rng):
    system = cases[name]
    n = system.n
    net = _net(n)
    cand = NeuralCandidate(net)
    lo, hi = _boxes(rng, 4, n, half)
    v_lo, v_hi = af.value_bounds(net, lo, hi)
    lie = af.lie_upper(net, system, lo, hi)
    z = 0.5 * (lo + hi)
    w = np.maximum(hi - z, z - lo)
    f = af.field(system, lo, hi, z, w)
    for k in range(4):
        X = _samples(rng, lo[k], hi[k], 20_000)
        v = net.value(X)
        assert v_lo[k] <= v.min() and v.max() <= v_hi[k]
        assert cand.lie(system, X).max() <= lie[k]
        d = X - z[k]
        lin = f.c[k] + d @ f.g[k].T
        assert np.all(np.abs(system.f(X) - lin) <= f.e[k])


def test_multiplier_bound_covers_the_part_to_prove(cases, rng):
    # boxes straddling both the level set {V = c} and the boundary of an ellipsoid E: the multiplier bound may
    # drop below the Lie derivative's max over the whole box, never below its max over box ∩ {V <= c} \ E
    system = cases["case2"]
    n = system.n
    net = _net(n, widths=(8, 8))
    cand = NeuralCandidate(net)
    P = np.eye(n)
    E = QuadraticSublevel(P, 0.04)  # only its P and c enter the multiplier bound
    d = rng.standard_normal((60, n))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    centres = d * 0.2  # on the boundary of E
    c = float(np.median(net.value(centres)))
    lo, hi = centres - 0.03, centres + 0.03
    plain = af.lie_upper(net, system, lo, hi)
    mult = af.lie_upper(net, system, lo, hi, level=c, exclude=E)
    assert np.all(mult <= plain)
    assert np.mean(mult < plain - 1e-6) > 0.5  # it helps on most of these boxes
    checked = 0
    for k in range(lo.shape[0]):
        X = _samples(rng, lo[k], hi[k], 5_000)
        X = X[(net.value(X) <= c) & ~E.contains(X)]
        if X.shape[0]:
            checked += 1
            assert cand.lie(system, X).max() <= mult[k]
    assert checked > 30


def test_dropped_remainder_is_caught(cases, rng, monkeypatch):
    # mutation: the Taylor model read without its remainder (sup = c + |g| . w, a zero second-order margin);
    # the same sample check then fails on many boxes, for V and for Vdot
    system = cases["case1"]
    net = _net(system.n)
    cand = NeuralCandidate(net)
    lo, hi = _boxes(rng, 40, system.n, 0.3)
    v_lo, v_hi = af.value_bounds(net, lo, hi)
    lie = af.lie_upper(net, system, lo, hi)
    monkeypatch.setattr(af.Aff, "upper", lambda self, w: self.c + self.spread(w))
    monkeypatch.setattr(af.Aff, "lower", lambda self, w: self.c - self.spread(w))
    b_lo, b_hi = af.value_bounds(net, lo, hi)
    b_lie = af.lie_upper(net, system, lo, hi)
    caught_v = caught_lie = 0
    for k in range(40):
        X = _samples(rng, lo[k], hi[k], 5_000)
        v, g = net.value(X), cand.lie(system, X)
        assert v_lo[k] <= v.min() and v.max() <= v_hi[k] and g.max() <= lie[k]  # the real bounds hold
        caught_v += int(v.min() < b_lo[k] or v.max() > b_hi[k])
        caught_lie += int(g.max() > b_lie[k])
    assert caught_v >= 10 and caught_lie >= 10


def test_affine_lie_bound_is_tighter_than_intervals(cases, rng):
    # measured on Case II boxes of half-width 0.025: the interval overestimate is about 3x the affine one
    system = cases["case2"]
    net = _net(system.n, widths=(8, 8))
    cand = NeuralCandidate(net)
    lo, hi = _boxes(rng, 200, system.n, 0.025)
    ua, ui = af.lie_upper(net, system, lo, hi), nb.lie_upper(net, system, lo, hi)
    top = np.array([cand.lie(system, _samples(rng, lo[k], hi[k], 300)).max() for k in range(200)])
    assert np.median(ua - top) < 0.7 * np.median(ui - top)


def test_value_forward_pass_equals_the_jacobian_pass():
    # `value` uses the forward pass alone; it must give phi_jac's values bit for bit (regions' contains rely on it)
    from certroa.regions import load_region

    net = load_region(Path(__file__).parents[2] / "data" / "neural_case2.npz").net
    X = np.random.default_rng(4).uniform(-1.2, 1.2, (3000, net.n))
    r = net.phi_jac(X)[0] - net.phi_jac(np.zeros((1, net.n)))[0]
    np.testing.assert_array_equal(net.value(X), np.sum(r * r, axis=1) + net.eps * np.sum(X * X, axis=1))
