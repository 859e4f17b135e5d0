"""`GPSurrogate`: exact GP regression of the 0/1 stability label with gpytorch (paper eqs. kernel, mll).

Kernel `ScaleKernel(RBFKernel)`: `k(x, x') = s2 exp(-||x - x'||^2 / (2 l^2))`, one isotropic length scale as
in the paper; zero prior mean (far from data mu -> 0, i.e. "unstable", the conservative side); fixed noise
`alpha` (the soft-label margin, never learned).  `(s2, l)` are refitted each round by maximising the exact
log marginal likelihood with Adam, warm-started, inside box constraints (the upper length-scale bound is
one half of the first-fit guard, `loop.py`: a first fit with a huge length scale makes every J tiny).

Exactness: gpytorch switches silently to CG/Lanczos above `max_cholesky_size` (800 by default).  Every fit
runs under `max_cholesky_size(EXACT_LIMIT)` with `EXACT_LIMIT` far above any data size the loop allows
(`ExpansionSettings.max_points`), and `fit` refuses data beyond it.  Predictions use `GPPosterior`, the
closed-form Cholesky posterior of the fitted hyperparameters (float64).
"""

from __future__ import annotations

import gpytorch
import numpy as np
import torch

from certroa.active.posterior import GPPosterior
from certroa.errors import ConfigError

#: data sizes up to this are solved by Cholesky (set deliberately; gpytorch's default is 800).
EXACT_LIMIT = 20_000


class _ExactGP(gpytorch.models.ExactGP):
    def __init__(self, X, y, likelihood, l_bounds, s_bounds):
        super().__init__(X, y, likelihood)
        self.mean_module = gpytorch.means.ZeroMean()
        rbf = gpytorch.kernels.RBFKernel(lengthscale_constraint=gpytorch.constraints.Interval(*l_bounds))
        self.covar_module = gpytorch.kernels.ScaleKernel(
            rbf, outputscale_constraint=gpytorch.constraints.Interval(*s_bounds))

    def forward(self, X):
        return gpytorch.distributions.MultivariateNormal(self.mean_module(X), self.covar_module(X))


class GPSurrogate:
    """Exact GP on 0/1 labels with fixed noise.

    Args:
        alpha: fixed observation noise (soft-label margin).
        lengthscale_bounds, outputscale_bounds: `(lo, hi)` box constraints of the MLL fit.
        fit_iters, fit_lr: Adam iterations and step size per fit.
    """

    def __init__(self, alpha: float, lengthscale_bounds=(0.02, 1.0), outputscale_bounds=(0.05, 4.0),
                 fit_iters: int = 60, fit_lr: float = 0.05):
        if alpha <= 0:
            raise ConfigError(f"GP noise alpha must be > 0, got {alpha}")
        self.alpha = float(alpha)
        self.l_bounds, self.s_bounds = tuple(map(float, lengthscale_bounds)), tuple(map(float, outputscale_bounds))
        self.fit_iters, self.fit_lr = int(fit_iters), float(fit_lr)
        self._raw = None  # raw hyperparameters of the last fit (warm start)
        self.posterior: GPPosterior | None = None
        self.info: dict = {}

    def fit(self, X: np.ndarray, y: np.ndarray) -> GPPosterior:
        """Refit `(s2, l)` on `(M, n)` states and `(M,)` 0/1 labels by the exact MLL; returns the posterior."""
        X = np.asarray(X, np.float64)
        y = np.asarray(y, np.float64)
        if X.ndim != 2 or y.shape != (X.shape[0],):
            raise ConfigError(f"GP data must be (M, n) states and (M,) labels, got {X.shape} and {y.shape}")
        if X.shape[0] > EXACT_LIMIT:
            raise ConfigError(f"{X.shape[0]} GP points exceed the exact-solve limit {EXACT_LIMIT}; "
                              "lower ExpansionSettings.max_points")
        Xt, yt = torch.as_tensor(X), torch.as_tensor(y)
        lik = gpytorch.likelihoods.FixedNoiseGaussianLikelihood(
            noise=torch.full((X.shape[0],), self.alpha, dtype=torch.float64), learn_additional_noise=False)
        model = _ExactGP(Xt, yt, lik, self.l_bounds, self.s_bounds).double()
        if self._raw is not None:
            model.covar_module.raw_outputscale.data.fill_(self._raw[0])
            model.covar_module.base_kernel.raw_lengthscale.data.fill_(self._raw[1])
        else:
            model.covar_module.outputscale = float(np.clip(np.var(y) + 0.25, *self.s_bounds)) * 0.999
            spread = float(np.mean(np.std(X, axis=0))) if X.shape[0] > 1 else 0.5
            model.covar_module.base_kernel.lengthscale = float(np.clip(0.3 * spread, *self.l_bounds))
        model.train()
        lik.train()
        mll = gpytorch.mlls.ExactMarginalLogLikelihood(lik, model)
        opt = torch.optim.Adam(model.covar_module.parameters(), lr=self.fit_lr)
        with gpytorch.settings.max_cholesky_size(EXACT_LIMIT), gpytorch.settings.cholesky_max_tries(0):
            exact_in_force = gpytorch.settings.max_cholesky_size.value() >= X.shape[0]
            for _ in range(self.fit_iters):
                opt.zero_grad()
                loss = -mll(model(Xt), yt)
                loss.backward()
                opt.step()
            with torch.no_grad():
                final_mll = float(mll(model(Xt), yt)) * X.shape[0]
        s2 = float(model.covar_module.outputscale.detach())
        ls = float(model.covar_module.base_kernel.lengthscale.detach().squeeze())
        self._raw = (float(model.covar_module.raw_outputscale.detach()),
                     float(model.covar_module.base_kernel.raw_lengthscale.detach().squeeze()))
        self.posterior = GPPosterior.from_data(X, y, s2, ls, self.alpha)
        self.info = {"outputscale": s2, "lengthscale": ls, "alpha": self.alpha, "mll": final_mll,
                     "points": int(X.shape[0]), "exact_cholesky": bool(exact_in_force)}
        return self.posterior

    def predict(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Predictive mean and latent std at `(m, n)` states (batched); requires a fit."""
        if self.posterior is None:
            raise ConfigError("GPSurrogate.predict called before fit")
        return self.posterior.mean_std(X)


def exact_log_marginal_likelihood(X, y, outputscale: float, lengthscale: float, alpha: float) -> float:
    """Closed-form eq. (mll) by numpy Cholesky, for checking the gpytorch fit."""
    X, y = np.asarray(X, float), np.asarray(y, float)
    D2 = np.sum((X[:, None, :] - X[None, :, :]) ** 2, axis=-1)
    K = outputscale * np.exp(-0.5 * D2 / lengthscale**2) + alpha * np.eye(len(y))
    L = np.linalg.cholesky(K)
    z = np.linalg.solve(L, y)
    return float(-0.5 * z @ z - np.sum(np.log(np.diag(L))) - 0.5 * len(y) * np.log(2 * np.pi))
