"""`GPSurrogate`: GP regression of the stability label with gpytorch (paper eqs. kernel, mll), exact or projected.

Kernel `ScaleKernel(RBFKernel)`, one length scale per coordinate when `ard` (automatic relevance determination;
the paper's isotropic kernel otherwise); zero prior mean (far from data mu -> 0, i.e. "unstable", the conservative
side); fixed noise `alpha` (the soft-label margin, never learned).  The hyperparameters are refitted each round by
maximising the exact log marginal likelihood with Adam (`certroa.active.mll_fit`: the gradient in closed form, the
same path as gpytorch's autograd at 3-4x less CPU), warm-started, inside box constraints (the upper length-scale
bound is one half of the first-fit guard, `loop.py`).

Two posteriors (`certroa.active.posterior`):
* `exact`: the exact GP of all the data given (the caller caps it, paper preset);
* `sparse`: the projected-process posterior of *all* the data through `inducing` inducing states, chosen by
  farthest-point sampling in the length-scale-scaled metric (queries first).  The MLL fit runs on the inducing
  states and their labels (an exact GP of at most `inducing` points: the hyperparameters of a well-spread subset);
  the posterior then uses every point, at cost `O(N m^2)`.  Why not gpytorch's own SGPR (`InducingPointKernel`)
  end to end: its collapsed bound needs the `N x m` cross-covariance at every Adam step (about 30x the cost of
  the subset fit at N = 30 000, m = 1000), and the readout needs the posterior in closed form anyway.

Exactness: gpytorch switches silently to CG/Lanczos above `max_cholesky_size` (800 by default).  Every fit runs
under `max_cholesky_size(EXACT_LIMIT)` with `EXACT_LIMIT` far above any data size a fit sees (the exact preset's
`max_points`, the sparse mode's `inducing`), and `fit` refuses more.  Predictions use `GPPosterior` (float64).
"""

from __future__ import annotations

import gpytorch
import numpy as np
import torch

from certroa.active.mll_fit import as_float32, fit_adam, to_raw
from certroa.active.posterior import GPPosterior
from certroa.errors import ConfigError

#: data sizes up to this are solved by Cholesky (set deliberately; gpytorch's default is 800).
EXACT_LIMIT = 20_000


class _ExactGP(gpytorch.models.ExactGP):
    def __init__(self, X, y, likelihood, l_bounds, s_bounds, ard_dims):
        super().__init__(X, y, likelihood)
        self.mean_module = gpytorch.means.ZeroMean()
        rbf = gpytorch.kernels.RBFKernel(ard_num_dims=ard_dims,
                                         lengthscale_constraint=gpytorch.constraints.Interval(*l_bounds))
        self.covar_module = gpytorch.kernels.ScaleKernel(
            rbf, outputscale_constraint=gpytorch.constraints.Interval(*s_bounds))

    def forward(self, X):
        return gpytorch.distributions.MultivariateNormal(self.mean_module(X), self.covar_module(X))


def farthest_points(X: np.ndarray, m: int, scale: np.ndarray, first: np.ndarray | None = None) -> np.ndarray:
    """Indices of up to `m` rows of `X` `(N, n)`: the rows `first` (e.g. the queries), then repeatedly the row
    farthest (metric `||(x - x') / scale||`) from those already chosen (Gonzalez 1985: a 2-approximation of the
    best covering radius)."""
    N = X.shape[0]
    if N <= m:
        return np.arange(N)
    Xs = X / scale
    chosen = list(np.asarray(first if first is not None else [], dtype=int)[:m])
    if not chosen:
        chosen = [int(np.argmin(np.linalg.norm(Xs, axis=1)))]
    d = torch.cdist(torch.as_tensor(Xs), torch.as_tensor(Xs[chosen])).square().amin(dim=1).numpy()
    while len(chosen) < m:
        j = int(np.argmax(d))
        chosen.append(j)
        d = np.minimum(d, ((Xs - Xs[j]) ** 2).sum(1))
    return np.asarray(chosen, dtype=int)


class GPSurrogate:
    """GP on stability labels with fixed noise (module docstring).

    Args:
        alpha: fixed observation noise (soft-label margin).
        lengthscale_bounds, outputscale_bounds: `(lo, hi)` box constraints of the MLL fit (absolute units).
        fit_iters, fit_lr: Adam iterations and step size of the first fit.
        refit_iters: Adam iterations of a warm-started refit (None: `fit_iters`).  The fit is most of a round's
            cost (one MLL step on 1000 states ~0.25 CPU s with gpytorch, ~0.1 in closed form, session 11; Van der
            Pol, 40 queries: 89 % of the loop's time at 60 gpytorch iterations per refit,
            benchmarks/results/expansion.md session 8); fewer steps from the last round's
            optimum are cheaper but may lag (Case I with 15: the stop rule fired at 18 queries).
        ard: one length scale per coordinate.
        sparse, inducing: projected posterior of all the data through at most `inducing` inducing states.
        backend: `closed_form` (default: `certroa.active.mll_fit`, the MLL's gradient in closed form, 4-5x
            cheaper) or `gpytorch` (the same model and Adam run through gpytorch's autograd: the reference).
    """

    def __init__(self, alpha: float, lengthscale_bounds=(0.02, 1.0), outputscale_bounds=(0.05, 4.0),
                 fit_iters: int = 60, fit_lr: float = 0.05, ard: bool = False, sparse: bool = False,
                 inducing: int = 1000, refit_iters: int | None = None, backend: str = "closed_form"):
        if alpha <= 0:
            raise ConfigError(f"GP noise alpha must be > 0, got {alpha}")
        self.alpha = float(alpha)
        self.l_bounds, self.s_bounds = tuple(map(float, lengthscale_bounds)), tuple(map(float, outputscale_bounds))
        self.fit_iters, self.fit_lr = int(fit_iters), float(fit_lr)
        self.refit_iters = self.fit_iters if refit_iters is None else int(refit_iters)
        self.ard, self.sparse, self.inducing = bool(ard), bool(sparse), int(inducing)
        if backend not in ("closed_form", "gpytorch"):
            raise ConfigError(f"GP fit backend must be 'closed_form' or 'gpytorch', got {backend!r}")
        self.backend = backend
        self._raw = None  # raw hyperparameters of the last fit (warm start)
        self._ls: np.ndarray | None = None
        self.posterior: GPPosterior | None = None
        self.info: dict = {}

    def fit(self, X: np.ndarray, y: np.ndarray, first: np.ndarray | None = None) -> GPPosterior:
        """Refit the hyperparameters on `(M, n)` states and `(M,)` labels and return the posterior.

        `first`: rows that must be inducing states in sparse mode (the oracle queries).
        """
        X = np.asarray(X, np.float64)
        y = np.asarray(y, np.float64)
        if X.ndim != 2 or y.shape != (X.shape[0],):
            raise ConfigError(f"GP data must be (M, n) states and (M,) labels, got {X.shape} and {y.shape}")
        n = X.shape[1]
        if self.sparse:
            scale = self._ls if self._ls is not None else np.ones(n)
            Z_idx = farthest_points(X, self.inducing, scale, first)
            Xf, yf = X[Z_idx], y[Z_idx]
        else:
            Xf, yf = X, y
        if Xf.shape[0] > EXACT_LIMIT:
            raise ConfigError(f"{Xf.shape[0]} GP points exceed the exact-solve limit {EXACT_LIMIT}; "
                              "lower ExpansionSettings.max_points (or use the sparse surrogate)")
        s2, ls, mll, exact_in_force = self._fit_hyper(Xf, yf)
        if self.sparse:
            # the inducing states of the new metric
            Z_idx = farthest_points(X, self.inducing, ls, first)
            self.posterior = GPPosterior.from_sparse(X, y, X[Z_idx], s2, ls, self.alpha)
        else:
            self.posterior = GPPosterior.from_data(X, y, s2, ls, self.alpha)
        self._ls = ls
        self.info = {"outputscale": s2, "lengthscale": float(np.exp(np.mean(np.log(ls)))),
                     "lengthscales": [float(v) for v in ls], "alpha": self.alpha, "mll": mll,
                     "points": int(X.shape[0]), "fit_points": int(Xf.shape[0]),
                     "inducing": int(self.posterior.Z.shape[0]), "exact_cholesky": bool(exact_in_force)}
        return self.posterior

    def _init_values(self, X: np.ndarray, y: np.ndarray) -> tuple[float, np.ndarray]:
        """First fit's start: outputscale `var(y) + 1/4` (clipped), length scales 0.3 x the data's spread."""
        n = X.shape[1]
        s2 = float(np.clip(np.var(y) + 0.25, *self.s_bounds)) * 0.999
        spread = np.std(X, axis=0) if X.shape[0] > 1 else np.full(n, 0.5)
        init = np.clip(0.3 * (spread if self.ard else np.full(n, np.mean(spread))), *self.l_bounds)
        return s2, (init if self.ard else init[:1])

    def _fit_hyper(self, X: np.ndarray, y: np.ndarray):
        if self.backend == "gpytorch":
            return self._fit_hyper_gpytorch(X, y)
        iters = self.fit_iters if self._raw is None else self.refit_iters
        if self._raw is None:
            s2, ls = self._init_values(X, y)
            s_b = tuple(as_float32(b) for b in self.s_bounds)
            l_b = tuple(as_float32(b) for b in self.l_bounds)
            raw = (float(to_raw(s2, s_b)), to_raw(ls, l_b))
        else:
            raw = self._raw
        s2, ls, logp, raw_s, raw_l = fit_adam(X, y, self.alpha, raw[0], raw[1], self.s_bounds, self.l_bounds,
                                              iters, self.fit_lr, self.ard)
        self._raw = (raw_s, raw_l)
        return s2, ls, logp, True

    def _fit_hyper_gpytorch(self, X: np.ndarray, y: np.ndarray):
        n = X.shape[1]
        Xt, yt = torch.as_tensor(X), torch.as_tensor(y)
        lik = gpytorch.likelihoods.FixedNoiseGaussianLikelihood(
            noise=torch.full((X.shape[0],), self.alpha, dtype=torch.float64), learn_additional_noise=False)
        model = _ExactGP(Xt, yt, lik, self.l_bounds, self.s_bounds, n if self.ard else None).double()
        kern = model.covar_module
        iters = self.fit_iters if self._raw is None else self.refit_iters
        if self._raw is not None:
            kern.raw_outputscale.data.fill_(self._raw[0])
            kern.base_kernel.raw_lengthscale.data.copy_(torch.as_tensor(self._raw[1]).reshape(
                kern.base_kernel.raw_lengthscale.shape))
        else:
            s2, init = self._init_values(X, y)
            kern.outputscale = s2
            kern.base_kernel.lengthscale = torch.as_tensor(init).reshape(1, -1)
        model.train()
        lik.train()
        mll = gpytorch.mlls.ExactMarginalLogLikelihood(lik, model)
        opt = torch.optim.Adam(kern.parameters(), lr=self.fit_lr)
        with gpytorch.settings.max_cholesky_size(EXACT_LIMIT), gpytorch.settings.cholesky_max_tries(0):
            exact_in_force = gpytorch.settings.max_cholesky_size.value() >= X.shape[0]
            for _ in range(iters):
                opt.zero_grad()
                loss = -mll(model(Xt), yt)
                loss.backward()
                opt.step()
            with torch.no_grad():
                final_mll = float(mll(model(Xt), yt)) * X.shape[0]
        s2 = float(kern.outputscale.detach())
        ls = np.broadcast_to(kern.base_kernel.lengthscale.detach().numpy().ravel(), (n,)).copy()
        self._raw = (float(kern.raw_outputscale.detach()),
                     kern.base_kernel.raw_lengthscale.detach().numpy().reshape(-1).copy())
        return s2, ls, final_mll, exact_in_force

    def predict(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Predictive mean and latent std at `(m, n)` states (batched); requires a fit."""
        if self.posterior is None:
            raise ConfigError("GPSurrogate.predict called before fit")
        return self.posterior.mean_std(X)


def exact_log_marginal_likelihood(X, y, outputscale: float, lengthscale, alpha: float) -> float:
    """Closed-form eq. (mll) by numpy Cholesky, for checking the gpytorch fit (lengthscale scalar or `(n,)`)."""
    X, y = np.asarray(X, float), np.asarray(y, float)
    D2 = np.sum(((X[:, None, :] - X[None, :, :]) / np.asarray(lengthscale, float)) ** 2, axis=-1)
    K = outputscale * np.exp(-0.5 * D2) + alpha * np.eye(len(y))
    L = np.linalg.cholesky(K)
    z = np.linalg.solve(L, y)
    return float(-0.5 * z @ z - np.sum(np.log(np.diag(L))) - 0.5 * len(y) * np.log(2 * np.pi))
