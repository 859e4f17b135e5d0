"""Rigorous bounds hold on 10^5 samples, and are useful (within 3x of the sampled maximum of ||Df||)."""

import numpy as np
import pytest

from certroa.systems.bounds import bounds_ball, bounds_box, bounds_window


def _ball_samples(rng, n, radius, m):
    d = rng.normal(size=(m, n))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d * radius * rng.uniform(0, 1, (m, 1)) ** (1 / n)


def _sampled_sup(system, X):
    f = np.linalg.norm(system.f(X), axis=1).max()
    df = np.linalg.norm(system.jacobian(X), ord=2, axis=(1, 2)).max()
    H = system.hessian(X)  # (m, n, n, n); ||D2f|| >= max over unit u of ||D2f[u, u]||, a lower estimate
    u = np.random.default_rng(1).normal(size=(X.shape[0], system.n))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    d2f = np.linalg.norm(np.einsum("mijk,mj,mk->mi", H, u, u), axis=1).max()
    return f, df, d2f


def test_ball_bounds_hold_and_are_tight(case, rng):
    X = _ball_samples(rng, case.n, 0.5, 100_000)
    b = bounds_ball(case, 0.5)
    f, df, d2f = _sampled_sup(case, X)
    assert f <= b.f and df <= b.df and d2f <= b.d2f
    assert b.df <= 3.0 * df


def test_window_bounds_hold(case, rng):
    w = case.evaluation.window
    X = rng.uniform(-w, w, (100_000, case.n))
    b = bounds_window(case)
    f, df, d2f = _sampled_sup(case, X)
    assert f <= b.f and df <= b.df and d2f <= b.d2f


def test_bounds_on_an_offset_box(case, rng):
    lo, hi = np.full(case.n, 0.2), np.full(case.n, 1.4)
    X = rng.uniform(lo, hi, (20_000, case.n))
    b = bounds_box(case, lo, hi)
    f, df, d2f = _sampled_sup(case, X)
    assert f <= b.f and df <= b.df and d2f <= b.d2f


def test_per_cell_interval_enclosure_of_f(case, rng):
    centres = rng.uniform(-1, 1, (500, case.n))
    half = rng.uniform(0.0, 0.3, (500, case.n))
    lo, hi = case.f_interval(centres - half, centres + half)
    for _ in range(20):
        X = centres + half * rng.uniform(-1, 1, centres.shape)
        F = case.f(X)
        assert np.all(F >= lo) and np.all(F <= hi)


@pytest.mark.parametrize("radius", [0.1, 0.5, 1.0])
def test_ball_bound_shrinks_with_radius(cases, radius):
    s = cases["case2"]
    assert bounds_ball(s, radius).f <= bounds_ball(s, 2 * radius).f
