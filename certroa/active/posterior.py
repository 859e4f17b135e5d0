"""`GPPosterior`: the closed-form posterior of a fitted SE-kernel GP, and rigorous bounds over cells.

With training states `X` `(M, n)`, labels `y` `(M,)`, kernel `k(x, x') = s2 exp(-||x - x'||^2 / (2 l^2))`
and noise `alpha`:

    a = (K + alpha I)^-1 y,     mu(x) = k(x)^T a,     sigma^2(x) = s2 - ||L^-1 k(x)||^2,

`L` the Cholesky factor of `K + alpha I` (eqs. gpmean, gpvar).  sigma is the latent (noise-free) std.

Cell bounds (a cell is a ball `B(c, r)`; an axis box fits in the ball of its half-diagonal):

* sigma: `sigma(x) = ||M^(1/2) phi(x)||` with `0 <= M <= I` in feature space, so `|sigma(x) - sigma(c)|
  <= ||phi(x) - phi(c)|| = sqrt(2 s2 (1 - exp(-r^2 / 2l^2)))`, which is `<= sqrt(s2) r / l` (the issue's bound).
* mu, three rigorous bounds of `|mu(x) - mu(c)|`, the smallest is used:
  - the issue's first-order bound `r sum_i |a_i| s2 exp(-1/2) / l` (`||grad k(., x_i)|| <= s2 exp(-1/2) / l`).
    With small alpha the a_i alternate in sign and `sum |a_i|` runs to thousands, so alone it needs tiny cells;
  - second order: `r ||grad mu(c)|| + r^2 / 2 sup_cell ||Hess mu||`.  The exact centre gradient carries the
    cancellation of the a_i; `||Hess k(., x_i)|| = (s2 / l^2) psi(u)`, `psi(u) = max(1, |u^2 - 1|) exp(-u^2/2)`,
    `u = ||x - x_i|| / l >= u_lo = max(d_i - r, 0) / l` on the cell.  The `exp` part is decreasing, so it is at
    most `exp(-u_lo^2/2)`; `g(u) = (u^2 - 1) exp(-u^2/2)` peaks at `u = sqrt 3` with `2 exp(-3/2)` and decreases
    beyond, so it is at most `g(u_lo)` when `u_lo >= sqrt 3`, else `2 exp(-3/2)`;
  - RKHS: `||mu||_H ||phi(x) - phi(c)||` with `||mu||_H^2 = a^T K a`.

A small absolute slack `ROUNDOFF` covers float64 round-off: an error e in sigma^2 moves sigma by up to
sqrt(e), and e ~ 1e-10 at the condition numbers of alpha = 1e-4, so 1e-4 on the LCB is ample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

ROUNDOFF = 1e-4




@dataclass
class GPPosterior:
    """Posterior arrays of a fitted GP; all float64.

    Attributes:
        X: `(M, n)` training states.  a: `(M,)` weights `(K + alpha I)^-1 y`.
        L_inv: `(M, M)` inverse of the lower Cholesky factor of `K + alpha I`.
        outputscale: signal variance `s2 = sigma_f^2`.  lengthscale: `l`.  alpha: noise.
    """

    X: np.ndarray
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
        return cls(Xt.numpy(), a.numpy(), L_inv.numpy(), float(outputscale), float(lengthscale), float(alpha))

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

    def cell_bounds(self, C, r, beta: float, batch: int = 4096) -> tuple[np.ndarray, np.ndarray]:
        """Rigorous bounds of `mu - beta sigma` over balls `B(C_k, r_k)` (module docstring).

        Args:
            C: `(m, n)` cell centres.  r: `(m,)` or scalar radii.  beta: LCB multiplier.
        Returns:
            `(lower, upper)`, each `(m,)`: `lower <= mu(x) - beta sigma(x) <= upper` for all x in the ball.
        """
        C = torch.as_tensor(np.asarray(C, np.float64).reshape(-1, self.n))
        r = torch.as_tensor(np.broadcast_to(np.asarray(r, np.float64), (C.shape[0],)).copy())
        l, s2 = self.lengthscale, self.outputscale
        g_peak = 2 * np.exp(-1.5)  # max of (u^2 - 1) exp(-u^2/2), at u = sqrt 3
        first_global = float(self._abs_a.sum()) * s2 * np.exp(-0.5) / l  # the global bound
        los, his = [], []
        for i in range(0, C.shape[0], batch):
            Ci, ri = C[i:i + batch], r[i:i + batch]
            D = torch.cdist(Ci, self._X)
            Ks = torch.exp(D.square().mul_(-0.5 / l**2)).mul_(s2)
            mu = Ks @ self._a
            sd = torch.sqrt(torch.clamp(s2 - (Ks @ self._Li.T).square_().sum(1), min=0.0))
            grad_c = ((Ks * self._a) @ self._X - mu[:, None] * Ci) / l**2
            u_lo = (D - ri[:, None]).clamp_(min=0.0).div_(l)
            e_lo = torch.exp(u_lo.square().mul_(-0.5))
            # psi_max <= max(exp(-u_lo^2/2), g_max); g_max = g(u_lo) beyond sqrt 3 (g decreasing), else g_peak
            u2 = u_lo.square_()
            psi = torch.where(u2 >= 3.0, e_lo * torch.clamp(u2 - 1, min=1.0), torch.clamp(e_lo, min=g_peak))
            hess = (s2 / l**2) * (psi @ self._abs_a)
            second = ri * grad_c.norm(dim=1) + 0.5 * ri.square() * hess
            dk = torch.sqrt(2 * s2 * (1 - torch.exp(-0.5 * ri.square() / l**2)))
            dmu = torch.minimum(torch.minimum(ri * first_global, second), self.rkhs_norm * dk)
            los.append(mu - dmu - beta * (sd + dk) - ROUNDOFF)
            his.append(mu + dmu - beta * torch.clamp(sd - dk, min=0.0) + ROUNDOFF)
        if not los:
            return np.zeros(0), np.zeros(0)
        return torch.cat(los).numpy(), torch.cat(his).numpy()

    def arrays(self) -> dict[str, np.ndarray]:
        return {"gp_X": np.asarray(self.X), "gp_a": np.asarray(self.a), "gp_L_inv": np.asarray(self.L_inv)}

    def params(self) -> dict:
        return {"outputscale": self.outputscale, "lengthscale": self.lengthscale, "alpha": self.alpha}
