"""Rigorous network bounds: never exceeded by 10^5 samples per box, right shapes, tight on small boxes."""

import numpy as np
import pytest
import torch

from certroa.certificates.neural import bounds as nb
from certroa.certificates.neural.candidate import NeuralCandidate
from certroa.certificates.neural.network import LyapunovNet


def _net(n, widths=(16, 16), seed=3):
    return LyapunovNet(n, widths, seed=seed).arrays()


def _boxes(rng, m, n, half):
    c = rng.uniform(-0.6, 0.6, (m, n))
    w = rng.uniform(0.2, 1.0, (m, n)) * half
    return c - w, c + w


def _hessians(net, X):
    mod = LyapunovNet.from_arrays(net)
    H = torch.func.vmap(torch.func.hessian(lambda x: mod(x[None])[0]))(torch.as_tensor(X))
    return H.detach().numpy()


@pytest.mark.parametrize("name", ["case1", "case2"])
def test_bounds_never_exceeded_by_samples(cases, name, rng):
    system = cases[name]
    n = system.n
    net = _net(n)
    cand = NeuralCandidate(net)
    lo, hi = _boxes(rng, 3, n, 0.08)
    cb = cand.cell_bounds(lo, hi)
    lie = cand.lie_upper(system, lo, hi)
    for k in range(3):
        X = rng.uniform(lo[k], hi[k], (100_000, n))
        X[:2**n] = np.stack(np.meshgrid(*[[0, 1]] * n, indexing="ij"), -1).reshape(-1, n) * (hi[k] - lo[k]) + lo[k]
        v, g = net.value(X), net.grad(X)
        assert cb.v_lo[k] <= v.min() and v.max() <= cb.v_hi[k]
        assert np.linalg.norm(g, axis=1).max() <= cb.grad_sup[k]
        assert np.einsum("mi,mi->m", g, system.f(X)).max() <= lie[k]
        H = _hessians(net, X[:1000])
        assert np.linalg.norm(H, 2, axis=(1, 2)).max() <= cb.hess_sup[k]


def test_shapes_and_point_boxes(rng):
    n, m = 3, 7
    net = _net(n, widths=(5, 6, 4))
    cand = NeuralCandidate(net, chunk=3)  # several chunks
    lo, hi = _boxes(rng, m, n, 0.1)
    cb = cand.cell_bounds(lo, hi)
    assert all(a.shape == (m,) for a in (cb.v_lo, cb.v_hi, cb.grad_sup, cb.hess_sup))
    enc = nb.enclose(net, lo, hi)
    assert enc.grad.lo.shape == (m, n) and enc.hess.lo.shape == (m, n, n)
    # degenerate boxes enclose the float64 point values
    X = rng.uniform(-1, 1, (m, n))
    pe = nb.enclose(net, X, X, second=False)
    assert np.all((pe.v.lo <= net.value(X)) & (net.value(X) <= pe.v.hi))
    assert np.all((pe.grad.lo <= net.grad(X)) & (net.grad(X) <= pe.grad.hi))
    assert np.all(pe.v.hi - pe.v.lo <= 1e-12 * (1 + np.abs(net.value(X))))


def test_bounds_tighten_on_small_boxes(cases, rng):
    system = cases["case2"]
    net = _net(system.n)
    cand = NeuralCandidate(net)
    for half in (1e-2, 1e-3):
        lo, hi = _boxes(rng, 4, system.n, half)
        cb = cand.cell_bounds(lo, hi)
        for k in range(4):
            X = rng.uniform(lo[k], hi[k], (20_000, system.n))
            v, g = net.value(X), net.grad(X)
            spread = v.max() - v.min()
            # interval width within a small factor of the sampled range, gradient bound within 15-25 %
            assert cb.v_hi[k] - cb.v_lo[k] <= 4.0 * spread + 1e-12
            assert cb.grad_sup[k] <= (1.25 if half > 5e-3 else 1.05) * np.linalg.norm(g, axis=1).max()


def test_tanh_second_derivative_enclosure():
    z = np.linspace(-4, 4, 40001)
    t = np.tanh(z)
    q = -2 * t * (1 - t * t)
    for a, b in [(-4, 4), (0.5, 0.8), (-0.9, -0.3), (1.0, 3.0), (-0.1, 0.2)]:
        iv = nb.tanh_dd(nb.Interval(np.tanh(np.array([a])), np.tanh(np.array([b]))))
        sel = (z >= a) & (z <= b)
        assert iv.lo[0] <= q[sel].min() and q[sel].max() <= iv.hi[0]
        assert iv.hi[0] - iv.lo[0] <= (q[sel].max() - q[sel].min()) + 1e-3
