"""The GP fit is exact (Cholesky, float64) at sizes beyond gpytorch's default CG switch, and bounded."""

import numpy as np

from certroa.active import GPPosterior, GPSurrogate
from certroa.active.surrogate import exact_log_marginal_likelihood


def _data(rng, m):
    X = rng.uniform(-1, 1, (m, 2))
    return X, (np.linalg.norm(X, axis=1) < 0.6).astype(float)


def test_exact_solve_in_force_above_default_cholesky_limit(rng):
    X, y = _data(rng, 900)  # > 800, where gpytorch would switch to CG / Lanczos by default
    gp = GPSurrogate(alpha=1e-3, fit_iters=3)
    gp.fit(X, y)
    assert gp.info["exact_cholesky"]
    assert gp.posterior.X.dtype == np.float64
    exact = exact_log_marginal_likelihood(X, y, gp.info["outputscale"], gp.info["lengthscale"], 1e-3)
    assert abs(gp.info["mll"] - exact) < 1e-6 * abs(exact)  # a stochastic log-det estimate would miss this


def test_posterior_matches_closed_form(rng):
    X, y = _data(rng, 60)
    gp = GPSurrogate(alpha=1e-2, fit_iters=20)
    post = gp.fit(X, y)
    Q = rng.uniform(-1, 1, (7, 2))
    s2, l = gp.info["outputscale"], gp.info["lengthscale"]
    def k(A, B):
        return s2 * np.exp(-0.5 * np.sum((A[:, None] - B[None]) ** 2, -1) / l**2)

    Kt = k(X, X) + 1e-2 * np.eye(len(X))
    mu = k(Q, X) @ np.linalg.solve(Kt, y)
    var = s2 - np.einsum("ij,ji->i", k(Q, X), np.linalg.solve(Kt, k(X, Q)))
    m, sd = post.mean_std(Q)
    np.testing.assert_allclose(m, mu, atol=1e-9)
    np.testing.assert_allclose(sd, np.sqrt(var), atol=1e-7)


def test_hyperparameter_bounds_hold(rng):
    X, y = _data(rng, 40)
    y[:] = 1.0  # all-positive data pushes the length scale up: the upper bound must hold
    gp = GPSurrogate(alpha=1e-4, lengthscale_bounds=(0.05, 0.3), fit_iters=80, fit_lr=0.2)
    gp.fit(X, y)
    assert 0.05 <= gp.info["lengthscale"] <= 0.3


def test_cell_bounds_enclose_sampled_values(rng):
    X, y = _data(rng, 80)
    post = GPPosterior.from_data(X, y, 0.4, 0.2, 1e-4)
    C = rng.uniform(-0.8, 0.8, (40, 2))
    r = 0.03
    lo, hi = post.cell_bounds(C, r, 3.0)
    U = rng.standard_normal((40, 200, 2))
    U *= (r * np.sqrt(rng.uniform(0, 1, (40, 200, 1)))) / np.linalg.norm(U, axis=-1, keepdims=True)
    vals = post.lcb((C[:, None] + U).reshape(-1, 2), 3.0).reshape(40, 200)
    assert np.all(vals >= lo[:, None]) and np.all(vals <= hi[:, None])


def test_ard_and_sparse_fit_use_every_point(rng):
    X = rng.uniform(-1, 1, (1500, 2))
    y = (np.abs(X[:, 0]) < 0.4).astype(float)  # depends on x1 only: ARD should make l2 the longer scale
    gp = GPSurrogate(alpha=1e-3, fit_iters=150, fit_lr=0.1, ard=True, sparse=True, inducing=300)
    post = gp.fit(X, y, first=np.arange(10))
    assert gp.info["points"] == 1500 and gp.info["inducing"] == 300 and gp.info["fit_points"] == 300
    rows = [np.flatnonzero((X == z).all(1))[0] for z in post.Z]
    assert post.kind == "sparse" and np.all(np.isin(np.arange(10), rows))
    assert gp.info["lengthscales"][1] > 2 * gp.info["lengthscales"][0]
    m, _ = post.mean_std(np.array([[0.0, 0.5], [0.9, 0.0]]))
    assert m[0] > 0.7 and m[1] < 0.3


def test_first_fit_runs_fit_iters_and_warm_refits_run_refit_iters(rng, monkeypatch):
    import torch

    steps = []
    step = torch.optim.Adam.step

    def counting(self, *a, **k):
        steps.append(1)
        return step(self, *a, **k)

    monkeypatch.setattr(torch.optim.Adam, "step", counting)
    X, y = _data(rng, 40)
    gp = GPSurrogate(alpha=1e-2, fit_iters=7, refit_iters=3)
    gp.fit(X, y)
    assert len(steps) == 7
    gp.fit(X[:30], y[:30])  # warm-started from the first fit
    assert len(steps) == 10
    assert len(GPSurrogate(alpha=1e-2, fit_iters=4).fit(X, y).a) and len(steps) == 14  # None: fit_iters
