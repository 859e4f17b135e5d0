"""Backward linear bound propagation (`crown.py`): never exceeded by dense samples, tighter than the first-order
Taylor models on the same cells, and a dropped relaxation term would be caught by the same sample check."""

import numpy as np
import pytest

from certroa.certificates.neural import affine as af
from certroa.certificates.neural import crown as cr
from certroa.certificates.neural.candidate import NeuralCandidate
from certroa.certificates.neural.network import LyapunovNet
from certroa.regions import QuadraticSublevel


def _net(n, widths=(8, 8), seed=3):
    return LyapunovNet(n, widths, seed=seed).arrays()


def _boxes(rng, m, n, half, spread=0.5):
    c = rng.uniform(-spread, spread, (m, n))
    w = rng.uniform(0.2, 1.0, (m, n)) * half
    return c - w, c + w


def _samples(rng, lo, hi, k):
    """k uniform states of the box and 64 of its corners (extremes of near-linear functions sit there)."""
    n = lo.size
    X = rng.uniform(lo, hi, (k, n))
    corners = lo + (hi - lo) * (rng.random((64, n)) < 0.5)
    return np.vstack([X, corners])


@pytest.mark.parametrize("name,half", [("case1", 0.3), ("case1", 0.02), ("case2", 0.06), ("case3", 0.03)])
def test_crown_bounds_never_exceeded_by_samples(cases, name, half, rng):
    system = cases[name]
    net = _net(system.n, (16, 16) if system.n == 2 else (8, 8))
    cand = NeuralCandidate(net)
    lo, hi = _boxes(rng, 12, system.n, half)
    v_lo, v_hi = cr.value_bounds(net, lo, hi)
    lie = cr.lie_upper(net, system, lo, hi)
    for k in range(lo.shape[0]):
        X = _samples(rng, lo[k], hi[k], 5000)
        v = net.value(X)
        assert v_lo[k] <= v.min() and v.max() <= v_hi[k]
        assert cand.lie(system, X).max() <= lie[k]


def test_crown_multiplier_bound_covers_the_part_to_prove(cases, rng):
    # boxes on the boundary of E and of {V <= c}: the bound may drop below the Lie derivative's max over the box,
    # never below its max over box ∩ {V <= c} \ E
    system = cases["case2"]
    n = system.n
    net = _net(n)
    cand = NeuralCandidate(net)
    E = QuadraticSublevel(np.eye(n), 0.04)  # only its P and c enter the multiplier bound
    d = rng.standard_normal((60, n))
    centres = 0.2 * d / np.linalg.norm(d, axis=1, keepdims=True)
    c = float(np.median(net.value(centres)))
    lo, hi = centres - 0.03, centres + 0.03
    plain = cr.lie_upper(net, system, lo, hi)
    mult = cr.lie_upper(net, system, lo, hi, level=c, exclude=E)
    assert np.all(mult <= plain) and np.mean(mult < plain - 1e-6) > 0.5
    checked = 0
    for k in range(lo.shape[0]):
        X = _samples(rng, lo[k], hi[k], 4000)
        X = X[(net.value(X) <= c) & ~E.contains(X)]
        if X.shape[0]:
            checked += 1
            assert cand.lie(system, X).max() <= mult[k]
    assert checked > 30


def test_crown_is_tighter_than_taylor_models_on_the_same_cells(cases, rng):
    # the claim of crown.py: backward substitution lets relaxation errors cancel (measured ~1.5x on 6-D cells)
    system = cases["case3"]
    net = _net(system.n)
    cand = NeuralCandidate(net)
    lo, hi = _boxes(rng, 60, system.n, 0.02)
    ua, uc = af.lie_upper(net, system, lo, hi), cr.lie_upper(net, system, lo, hi)
    top = np.array([cand.lie(system, _samples(rng, lo[k], hi[k], 400)).max() for k in range(60)])
    assert np.median(uc - top) < np.median(ua - top)
    both = NeuralCandidate(net, bounds="affine+crown").lie_upper(system, lo, hi)
    assert np.all(both <= np.minimum(ua, uc) + 1e-15)


def _drop_curvature(lo, hi, g, dg, ddg_range):
    """Mutant of `relax_smooth`: the tangent at the centre with no curvature offset on either side."""
    c = 0.5 * (lo + hi)
    a = dg(c)
    b = g(c) - a * c
    return cr.Relax(a, b, a, b)


def _centre_plane_without_offset(self, L, p, q, w):
    """Mutant of `_Pass.product`: `c_q p + c_p q - c_p c_q` without the bound of the second-order term dp dq."""
    self.const -= np.einsum("mkj,mj->mk", L, p.c * q.c)
    return L * q.c[:, None], L * p.c[:, None]


RELAXATIONS = {"tanh": (cr.relax_tanh, np.tanh), "sech2": (cr.relax_sech2, lambda v: 1.0 - np.tanh(v) ** 2),
               "square": (cr.relax_square, np.square)}


def _relaxation_violations(relax, g, rng, k=400):
    lo = rng.uniform(-3, 3, k)
    hi = lo + rng.uniform(1e-6, 2.5, k)
    rx = relax(lo[None], hi[None])
    t = np.linspace(0, 1, 257)
    X = lo[:, None] + t[None] * (hi - lo)[:, None]
    y = g(X)
    below = y < rx.aL[0][:, None] * X + rx.bL[0][:, None]
    above = y > rx.aU[0][:, None] * X + rx.bU[0][:, None]
    return int(np.sum(np.any(below | above, axis=1)))


@pytest.mark.parametrize("name", sorted(RELAXATIONS))
def test_relaxations_hold_on_dense_samples_and_a_dropped_curvature_offset_is_caught(name, rng, monkeypatch):
    relax, g = RELAXATIONS[name]
    assert _relaxation_violations(relax, g, rng) == 0
    if name != "square":  # tangent / chord of tanh and sech^2 without their curvature offsets
        monkeypatch.setattr(cr, "relax_smooth", _drop_curvature)
        assert _relaxation_violations(relax, g, rng) > 100


def test_dropped_product_offset_is_caught(cases, rng, monkeypatch):
    system = cases["case1"]
    net = _net(system.n, (16, 16))
    cand = NeuralCandidate(net)
    lo, hi = _boxes(rng, 40, system.n, 0.05)
    good = cr.lie_upper(net, system, lo, hi, combine=False)
    monkeypatch.setattr(cr._Pass, "product", _centre_plane_without_offset)
    bad = cr.lie_upper(net, system, lo, hi, combine=False)  # the backward pass alone (no Taylor-model min)
    caught = 0
    for k in range(40):
        g = cand.lie(system, _samples(rng, lo[k], hi[k], 3000))
        assert g.max() <= good[k]
        caught += int(g.max() > bad[k])
    assert caught >= 5
