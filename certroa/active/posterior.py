"""`GPPosterior`: the closed-form posterior of a fitted SE-kernel GP, and rigorous bounds over cells.

With training states `X` `(M, n)`, labels `y` `(M,)`, kernel `k(x, x') = s2 exp(-||x - x'||^2 / (2 l^2))`
and noise `alpha`:

    a = (K + alpha I)^-1 y,     mu(x) = k(x)^T a,     sigma^2(x) = s2 - ||L^-1 k(x)||^2,

`L` the Cholesky factor of `K + alpha I` (eqs. gpmean, gpvar).  sigma is the latent (noise-free) std.

Rigorous bounds of `mu - beta sigma` over cells are in `certroa.active.cell_bounds`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass
class GPPosterior:
    """Posterior arrays of a fitted GP; all float64.

    Attributes:
        X: `(M, n)` training states.  y: `(M,)` labels.  a: `(M,)` weights `(K + alpha I)^-1 y`.
        L_inv: `(M, M)` inverse of the lower Cholesky factor of `K + alpha I`.
        outputscale: signal variance `s2 = sigma_f^2`.  lengthscale: `l`.  alpha: noise.
    """

    X: np.ndarray
    y: np.ndarray
    a: np.ndarray
    L_inv: np.ndarray
    outputscale: float
    lengthscale: float
    alpha: float

    def __post_init__(self):
        self._X = torch.as_tensor(np.asarray(self.X, np.float64))
        self._a = torch.as_tensor(np.asarray(self.a, np.float64))
        self._Li = torch.as_tensor(np.asarray(self.L_inv, np.float64))
        self._abs_a = self._a.abs()
        K = self.outputscale * torch.exp(-0.5 * torch.cdist(self._X, self._X).square() / self.lengthscale**2)
        self.rkhs_norm = float(torch.sqrt(torch.clamp(self._a @ K @ self._a, min=0.0))) * (1 + 1e-9)

    @classmethod
    def from_data(cls, X, y, outputscale: float, lengthscale: float, alpha: float) -> "GPPosterior":
        """Exact Cholesky solve of `K + alpha I` (float64)."""
        Xt = torch.as_tensor(np.asarray(X, np.float64))
        yt = torch.as_tensor(np.asarray(y, np.float64))
        K = outputscale * torch.exp(-0.5 * torch.cdist(Xt, Xt).square() / lengthscale**2)
        K = K + alpha * torch.eye(Xt.shape[0], dtype=torch.float64)
        L = torch.linalg.cholesky(K)
        a = torch.cholesky_solve(yt[:, None], L)[:, 0]
        L_inv = torch.linalg.solve_triangular(L, torch.eye(Xt.shape[0], dtype=torch.float64), upper=False)
        return cls(Xt.numpy(), yt.numpy(), a.numpy(), L_inv.numpy(), float(outputscale), float(lengthscale),
                   float(alpha))

    @property
    def n(self) -> int:
        return self.X.shape[1]

    def _dist(self, C: torch.Tensor) -> torch.Tensor:
        return torch.cdist(C, self._X)

    def _mu_sigma_from_dist(self, D: torch.Tensor):
        Ks = self.outputscale * torch.exp(-0.5 * D.square() / self.lengthscale**2)
        mu = Ks @ self._a
        V = Ks @ self._Li.T
        var = torch.clamp(self.outputscale - V.square().sum(1), min=0.0)
        return mu, var.sqrt()

    def mean_std(self, X, batch: int = 4096) -> tuple[np.ndarray, np.ndarray]:
        """Predictive mean and latent std at `(m, n)` states, in batches; returns two `(m,)` arrays."""
        X = torch.as_tensor(np.asarray(X, np.float64).reshape(-1, self.n))
        mus, sds = [], []
        for i in range(0, X.shape[0], batch):
            mu, sd = self._mu_sigma_from_dist(self._dist(X[i:i + batch]))
            mus.append(mu)
            sds.append(sd)
        if not mus:
            return np.zeros(0), np.zeros(0)
        return torch.cat(mus).numpy(), torch.cat(sds).numpy()

    def lcb(self, X, beta: float) -> np.ndarray:
        mu, sd = self.mean_std(X)
        return mu - beta * sd

    def cell_bounds(self, C, r, beta: float, basis=None, centre: bool = False, batch: int = 1024):
        """Rigorous bounds of `mu - beta sigma` over cells; see `certroa.active.cell_bounds.lcb_cell_bounds`."""
        from certroa.active.cell_bounds import lcb_cell_bounds

        return lcb_cell_bounds(self, C, r, beta, basis=basis, centre=centre, batch=batch)

    def arrays(self) -> dict[str, np.ndarray]:
        """What a saved region stores: the data only; `from_saved` redoes the Cholesky solve."""
        return {"gp_X": np.asarray(self.X), "gp_y": np.asarray(self.y)}

    def params(self) -> dict:
        return {"outputscale": self.outputscale, "lengthscale": self.lengthscale, "alpha": self.alpha}

    @classmethod
    def from_saved(cls, params: dict, arrays: dict) -> "GPPosterior":
        return cls.from_data(arrays["gp_X"], arrays["gp_y"], params["outputscale"], params["lengthscale"],
                             params["alpha"])
