"""The closed-form MLL fit (`certroa.active.mll_fit`) is gpytorch's fit: same likelihood, same gradient, same Adam
path (checked against gpytorch's autograd and against a finite difference of the numpy likelihood)."""

import numpy as np
import pytest

from certroa.active import GPSurrogate
from certroa.active.mll_fit import log_marginal_likelihood
from certroa.active.surrogate import exact_log_marginal_likelihood
from certroa.errors import ConfigError


def _data(rng, m, n):
    X = rng.uniform(-1, 1, (m, n))
    return X, np.tanh(1.0 - 3.0 * np.linalg.norm(X, axis=1)) + 0.01 * rng.standard_normal(m)


def test_likelihood_matches_the_reference_formula(rng):
    X, y = _data(rng, 120, 3)
    ls = np.array([0.3, 0.5, 0.4])
    got = log_marginal_likelihood(X, y, 0.7, ls, 1e-3, grad=False)
    assert got == pytest.approx(exact_log_marginal_likelihood(X, y, 0.7, ls, 1e-3), rel=1e-11)


def test_gradient_matches_central_differences(rng):
    X, y = _data(rng, 80, 3)
    s2, ls, alpha = 0.6, np.array([0.35, 0.5, 0.45]), 1e-2
    _, g_s2, g_ls = log_marginal_likelihood(X, y, s2, ls, alpha)
    h = 1e-6
    f = lambda s, lv: log_marginal_likelihood(X, y, s, lv, alpha, grad=False)  # noqa: E731
    assert g_s2 == pytest.approx((f(s2 + h, ls) - f(s2 - h, ls)) / (2 * h), rel=1e-5)
    for d in range(3):
        e = np.eye(3)[d] * h
        assert g_ls[d] == pytest.approx((f(s2, ls + e) - f(s2, ls - e)) / (2 * h), rel=1e-5)


@pytest.mark.parametrize("ard", [True, False])
def test_fit_and_warm_refit_follow_gpytorch(rng, ard):
    X, y = _data(rng, 150, 3)
    X2 = np.vstack([X, rng.uniform(-1, 1, (30, 3))])
    y2 = np.r_[y, np.tanh(1.0 - 3.0 * np.linalg.norm(X2[150:], axis=1))]
    fits = {}
    for backend in ("gpytorch", "closed_form"):
        gp = GPSurrogate(1e-3, (0.1, 1.0), (0.05, 4.0), fit_iters=25, refit_iters=10, ard=ard, backend=backend)
        fits[backend] = [gp._fit_hyper(X, y), gp._fit_hyper(X2, y2)]  # the second is warm-started
    for ref, got in zip(fits["gpytorch"], fits["closed_form"], strict=True):
        assert got[0] == pytest.approx(ref[0], rel=1e-5)
        np.testing.assert_allclose(got[1], ref[1], rtol=1e-5)
        assert got[2] == pytest.approx(ref[2], rel=1e-6)  # gpytorch forms the log det its own way
    assert fits["closed_form"][0][0] != fits["closed_form"][1][0]  # the refit moved: not a vacuous comparison


def test_not_positive_definite_raises(rng):
    X = np.zeros((5, 2))  # five equal states: K = s2 * ones + alpha I, indefinite with a negative alpha
    with pytest.raises(ConfigError, match="positive definite"):
        log_marginal_likelihood(X, np.ones(5), 1.0, np.ones(2), -1e-3)


def test_unknown_backend_refused():
    with pytest.raises(ConfigError, match="backend"):
        GPSurrogate(1e-3, backend="scipy")


def test_start_on_a_bound_still_fits(rng):
    """A start clipped onto the lower length-scale bound (float32 bounds put it just outside, where gpytorch
    refuses) is moved inside: the fit runs (no NaN from the logit of a negative share) and stays in the bounds."""
    X, y = _data(rng, 60, 2)
    gp = GPSurrogate(1e-3, (0.1, 1.0), (0.05, 4.0), fit_iters=40, fit_lr=0.1, ard=True)
    s2, ls, logp, _ = gp._fit_hyper(X * 0.1, y)  # spread 0.06: 0.3 x spread is below 0.1, clipped to it
    assert np.all(np.isfinite(ls)) and np.isfinite(logp) and np.all((ls > 0.1) & (ls <= 1.0))
