"""The GP's hyperparameter fit by Adam on the exact log marginal likelihood, with its gradient in closed form.

The same optimisation as gpytorch's (`ExactGP` + `ExactMarginalLogLikelihood` + `torch.optim.Adam` on the raw
parameters of `Interval` constraints, `GPSurrogate(backend="gpytorch")`): the loss `-log p(y | X) / M` of

    K = s2 E + alpha I,     E_ij = exp(-1/2 sum_d (x_id - x_jd)^2 / l_d^2),
    log p(y | X) = -1/2 y^T K^-1 y - sum_i log L_ii - M/2 log(2 pi),     L L^T = K (Cholesky),

over raw parameters `r` with `s2 = lo + (hi - lo) sigmoid(r_s)` and `l_d = lo + (hi - lo) sigmoid(r_d)` (gpytorch's
`Interval`: its bounds are stored in float32, rounded the same way here), Adam with torch's own update rule
(`torch.optim.Adam`, the gradient set by hand).  The gradient (Rasmussen and Williams 2006, eq. 5.9), with
`a = K^-1 y`, `H = (a a^T - K^-1) o E` (elementwise) and `r = H 1`:

    d log p / d s2  = 1/2 sum_ij H_ij,
    d log p / d l_d = s2 / l_d^3 (sum_i x_id^2 r_i - x_d^T H x_d)      (= 1/2 s2 / l_d^3 sum_ij H_ij (x_id - x_jd)^2).

Why not gpytorch's autograd (the model the surrogate defines is the same): its backward through the `M x M`
Cholesky and the ARD distance tensor cost 4-5x this closed form (M = 1000, n = 4, one thread: ~0.5 CPU s a step
against ~0.1 under the same load, session 11, benchmarks/results/expansion.md), and the fit is most of the
expansion's time (60 steps a round).  The Cholesky is LAPACK's (`dpotrf`), `K^-1` from it (`dpotri`); no jitter is
added (gpytorch's fit ran with `cholesky_max_tries(0)` too): a matrix that is not positive definite raises.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.linalg import lapack

from certroa.errors import ConfigError

_LOG_2PI = float(np.log(2.0 * np.pi))


def as_float32(v: float) -> float:
    """`v` as gpytorch stores a constraint's bound (float32, the default dtype when the model is built)."""
    return float(np.float32(v))


def to_raw(value, bounds) -> np.ndarray:
    """The raw parameter of `value` inside `Interval(lo, hi)` (gpytorch's `inv_sigmoid` of `(v - lo) / (hi - lo)`).

    A value on (or, by the float32 rounding of the bounds, just past) a bound is moved `1e-6 (hi - lo)` inside:
    gpytorch refuses such a start; here Adam can still leave it (its steps do not scale with the sigmoid's slope)."""
    lo, hi = bounds
    p = np.clip((np.asarray(value, np.float64) - lo) / (hi - lo), 1e-6, 1.0 - 1e-6)
    return np.log(p) - np.log1p(-p)


def from_raw(raw, bounds) -> np.ndarray:
    """`lo + (hi - lo) sigmoid(raw)` and its derivative in `raw`."""
    lo, hi = bounds
    sg = 1.0 / (1.0 + np.exp(-np.asarray(raw, np.float64)))
    return lo + (hi - lo) * sg, (hi - lo) * sg * (1.0 - sg)


def log_marginal_likelihood(X: np.ndarray, y: np.ndarray, s2: float, ls: np.ndarray, alpha: float,
                            grad: bool = True):
    """`log p(y | X)` of `(M, n)` states and `(M,)` targets (module docstring), and with `grad` its derivatives
    `(d/d s2, (n,) d/d l_d)`.  Raises ConfigError when `K` is not positive definite."""
    M = X.shape[0]
    Xs = X / ls
    sq = np.einsum("ij,ij->i", Xs, Xs)
    D = sq[:, None] + sq[None, :] - 2.0 * (Xs @ Xs.T)
    np.maximum(D, 0.0, out=D)
    E = np.exp(-0.5 * D, out=D)
    K = s2 * E
    K[np.diag_indices(M)] += alpha
    L, info = lapack.dpotrf(K, lower=1, clean=1, overwrite_a=1)
    if info != 0:
        raise ConfigError(f"GP kernel matrix not positive definite (dpotrf info {info}) at outputscale {s2}, "
                          f"length scales {ls}; raise ExpansionSettings.alpha")
    a, _ = lapack.dpotrs(L, y, lower=1)
    logp = -0.5 * float(y @ a) - float(np.log(np.diag(L)).sum()) - 0.5 * M * _LOG_2PI
    if not grad:
        return logp
    Ki, _ = lapack.dpotri(L, lower=1, overwrite_c=1)  # lower triangle of K^-1
    Ki = np.tril(Ki)
    Ki += np.tril(Ki, -1).T
    H = np.outer(a, a)
    H -= Ki
    H *= E
    r = H.sum(axis=1)
    d_s2 = 0.5 * float(r.sum())
    HX = H @ X
    d_ls = s2 / ls ** 3 * ((X ** 2).T @ r - np.einsum("id,id->d", X, HX))
    return logp, d_s2, d_ls


def fit_adam(X: np.ndarray, y: np.ndarray, alpha: float, raw_s: float, raw_l: np.ndarray, s_bounds, l_bounds,
             iters: int, lr: float, ard: bool):
    """Adam on the raw parameters (module docstring) from `raw_s` (scalar) and `raw_l` (`(n,)`, or `(1,)` when not
    `ard`: one shared length scale).  Returns `(s2, ls (n,), log p at the end, raw_s, raw_l)`."""
    n = X.shape[1]
    s_b = tuple(as_float32(b) for b in s_bounds)
    l_b = tuple(as_float32(b) for b in l_bounds)
    p_s = torch.tensor(float(raw_s), dtype=torch.float64, requires_grad=True)
    p_l = torch.tensor(np.asarray(raw_l, np.float64).reshape(-1), dtype=torch.float64, requires_grad=True)
    opt = torch.optim.Adam([p_s, p_l], lr=lr)
    M = X.shape[0]

    def values():
        s2, ds = from_raw(p_s.detach().numpy(), s_b)
        lv, dl = from_raw(p_l.detach().numpy(), l_b)
        return float(s2), float(ds), np.broadcast_to(lv, (n,)).copy(), dl

    for _ in range(int(iters)):
        s2, ds, ls, dl = values()
        _, g_s2, g_ls = log_marginal_likelihood(X, y, s2, ls, alpha)
        g_l = g_ls if ard else np.array([g_ls.sum()])
        opt.zero_grad()
        p_s.grad = torch.tensor(-g_s2 * ds / M, dtype=torch.float64)
        p_l.grad = torch.as_tensor(-g_l * dl / M, dtype=torch.float64)
        opt.step()
    s2, _, ls, _ = values()
    logp = log_marginal_likelihood(X, y, s2, ls, alpha, grad=False)
    return s2, ls, logp, float(p_s.detach()), p_l.detach().numpy().copy()
