"""`GPPosterior`: the closed-form posterior of a fitted SE-kernel GP with one length scale per coordinate (ARD).

Kernel `k(x, x') = s2 exp(-1/2 sum_d (x_d - x'_d)^2 / l_d^2)` (the paper's isotropic eq. kernel when all `l_d` are
equal).  Every posterior here has the one form

    mu(x) = sum_i a_i k(x, z_i),       sigma^2(x) = s2 - ||W k_Z(x)||^2,       k_Z(x) = (k(x, z_i))_i,

centres `Z` `(M, n)`, weights `a` `(M,)`, a square factor `W` `(M, M)` with `Phi_Z W^T W Phi_Z^T` between 0 and I
in feature space, so that `sigma(x) = ||M^(1/2) phi(x)||` with `0 <= M <= I` (what `cell_bounds` relies on).
sigma is the latent (noise-free) std.  Two builders:

* `from_data` (exact, paper eqs. gpmean, gpvar): `Z = X`, `a = (K + alpha I)^-1 y`, `W = L^-1`, `L L^T = K + alpha I`.
* `from_sparse` (projected process / SGPR, Titsias 2009, the model of gpytorch's `InducingPointKernel`): all `N`
  training states enter through `m` inducing states `Z`, at cost `O(N m^2)` to build and `O(m^2)` per prediction:
      Sigma = (Kzz + eps I + Kzx Kxz / alpha)^-1,     a = Sigma Kzx y / alpha,
      sigma^2(x) = s2 - k^T ((Kzz + eps I)^-1 - Sigma) k.
  With `Lz Lz^T = Kzz + eps I`, `A = Lz^-1 Kzx / sqrt(alpha)`, `B = I + A A^T = U diag(lam) U^T`:
      `Sigma = Lz^-T B^-1 Lz^-1`, `a = Lz^-T B^-1 A y / sqrt(alpha)`, `W = diag(sqrt(1 - 1/lam)) U^T Lz^-1`
  (`(Kzz + eps I)^-1 - Sigma = Lz^-T (I - B^-1) Lz^-1` is PSD and at most `(Kzz + eps I)^-1`: 0 <= M <= I holds).
  A is formed chunk by chunk (triangular solves), never `Kzx Kxz`, which would square the condition number.

`var_err` is an estimate of the absolute round-off error of the computed `sigma^2` (used as a slack by the cell
bounds): `64 eps s2 M sqrt(kappa)` for the exact solve (`kappa <= 1 + M s2 / alpha`, the condition number of
`K + alpha I`); `64 eps s2 (m sqrt(kappa_z) + lam_max)` for the projected one (`kappa_z <= 1 + m s2 / eps_jit`;
an eigenvalue of B is off by about `eps lam_max`, which moves `1 - 1/lam` by as much).

Rigorous bounds of `mu - beta sigma` over cells are in `certroa.active.cell_bounds`.
"""

from __future__ import annotations

import numpy as np
import torch

_EPS = float(np.finfo(np.float64).eps)
#: relative jitter of Kzz in the projected posterior (`eps = JITTER * s2`): part of the model it defines
JITTER = 1e-6


def _lengths(lengthscale, n: int) -> np.ndarray:
    ls = np.broadcast_to(np.asarray(lengthscale, np.float64).ravel(), (n,)).copy()
    if not np.all(ls > 0):
        raise ValueError(f"length scales must be positive, got {ls}")
    return ls


def _kernel(A: torch.Tensor, B: torch.Tensor, s2: float) -> torch.Tensor:
    """SE kernel of already scaled states (unit length scale)."""
    return torch.exp(torch.cdist(A, B).square().mul_(-0.5)).mul_(s2)


def _cross_kernel(A: torch.Tensor, B: torch.Tensor, half_sq_b: torch.Tensor, s2: float) -> torch.Tensor:
    """`_kernel(A, B, s2)` for predictions, from `-||a - b||^2 / 2 = a.b - ||a||^2/2 - ||b||^2/2` (one GEMM with
    `half_sq_b = -||b||^2 / 2` as its bias, no square root and square): 2.5x faster than `_kernel` on 1000 centres
    in 6-D (measured, one thread).  The exponent is clamped at 0 (its cancellation can leave +1e-14 where a = b);
    its round-off, about eps (||a||^2 + ||b||^2), is of the size of `torch.cdist`'s own (which forms the same sum
    for more than 25 rows), so the predictions agree with `_kernel`'s to ~1e-14 and `var_err` still covers them."""
    E = torch.addmm(half_sq_b, A, B.T)
    E.sub_(A.square().sum(1, keepdim=True).mul_(0.5)).clamp_(max=0.0)
    return E.exp_().mul_(s2)


class GPPosterior:
    """Posterior arrays of a fitted GP (module docstring); all float64.

    Attributes:
        Z: `(M, n)` centres.  a: `(M,)` weights.  W: `(M, M)` variance factor.
        outputscale: `s2`.  lengthscale: `(n,)` per coordinate.  alpha: observation noise.
        X, y: `(N, n)`, `(N,)` the training data (the same as Z for an exact posterior).
        kind: `exact` or `sparse`.  var_err: round-off estimate of `sigma^2`.
    """

    def __init__(self, Z, a, W, outputscale: float, lengthscale, alpha: float, var_err: float, X=None, y=None,
                 kind: str = "exact"):
        self.Z = np.asarray(Z, np.float64)
        self.lengthscales = _lengths(lengthscale, self.Z.shape[1])
        self.a = np.asarray(a, np.float64)
        self.W = np.asarray(W, np.float64)
        self.outputscale, self.alpha, self.var_err = float(outputscale), float(alpha), float(var_err)
        self.X = self.Z if X is None else np.asarray(X, np.float64)
        self.y = np.asarray(y, np.float64) if y is not None else None
        self.kind = kind
        self._Zs = torch.as_tensor(self.Z / self.lengthscales)
        self._a = torch.as_tensor(self.a)
        self._W = torch.as_tensor(self.W)
        self._abs_a = self._a.abs()
        K = _kernel(self._Zs, self._Zs, self.outputscale)
        self.rkhs_norm = float(torch.sqrt(torch.clamp(self._a @ K @ self._a, min=0.0))) * (1 + 1e-9)

    # -- builders ---------------------------------------------------------------------------------
    @classmethod
    def from_data(cls, X, y, outputscale: float, lengthscale, alpha: float) -> "GPPosterior":
        """Exact Cholesky solve of `K + alpha I` (float64)."""
        X = np.asarray(X, np.float64)
        ls = _lengths(lengthscale, X.shape[1])
        Xs = torch.as_tensor(X / ls)
        yt = torch.as_tensor(np.asarray(y, np.float64))
        M = Xs.shape[0]
        K = _kernel(Xs, Xs, outputscale) + alpha * torch.eye(M, dtype=torch.float64)
        L = torch.linalg.cholesky(K)
        a = torch.cholesky_solve(yt[:, None], L)[:, 0]
        L_inv = torch.linalg.solve_triangular(L, torch.eye(M, dtype=torch.float64), upper=False)
        var_err = 64 * _EPS * M * outputscale * np.sqrt(1 + M * outputscale / alpha)
        return cls(X, a.numpy(), L_inv.numpy(), outputscale, ls, alpha, var_err, X, yt.numpy(), "exact")

    @classmethod
    def from_sparse(cls, X, y, Z, outputscale: float, lengthscale, alpha: float, chunk: int = 4096) -> "GPPosterior":
        """Projected posterior of all `(N, n)` states `X` with labels `y` through the `(m, n)` inducing states `Z`."""
        X, Z = np.asarray(X, np.float64), np.asarray(Z, np.float64)
        ls = _lengths(lengthscale, X.shape[1])
        Xs, Zs = torch.as_tensor(X / ls), torch.as_tensor(Z / ls)
        yt = torch.as_tensor(np.asarray(y, np.float64))
        m = Zs.shape[0]
        eye = torch.eye(m, dtype=torch.float64)
        jit = JITTER * outputscale
        Lz = torch.linalg.cholesky(_kernel(Zs, Zs, outputscale) + jit * eye)
        AAt = torch.zeros((m, m), dtype=torch.float64)
        Ay = torch.zeros(m, dtype=torch.float64)
        for i in range(0, Xs.shape[0], chunk):
            A = torch.linalg.solve_triangular(Lz, _kernel(Zs, Xs[i:i + chunk], outputscale), upper=False)
            A /= np.sqrt(alpha)
            AAt += A @ A.T
            Ay += A @ yt[i:i + chunk]
        lam, U = torch.linalg.eigh(eye + AAt)
        lam = torch.clamp(lam, min=1.0)  # B >= I exactly; round-off may put an eigenvalue a hair below 1
        Lz_inv = torch.linalg.solve_triangular(Lz, eye, upper=False)
        a = Lz_inv.T @ (U @ ((U.T @ Ay) / lam)) / np.sqrt(alpha)
        W = torch.sqrt(1.0 - 1.0 / lam)[:, None] * (U.T @ Lz_inv)
        var_err = 64 * _EPS * outputscale * (m * np.sqrt(1 + m / JITTER) + float(lam.max()))
        return cls(Z, a.numpy(), W.numpy(), outputscale, ls, alpha, var_err, X, yt.numpy(), "sparse")

    # -- predictions --------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.Z.shape[1]

    @property
    def lengthscale(self) -> float:
        """The geometric mean length scale (the one length scale of an isotropic fit)."""
        return float(np.exp(np.mean(np.log(self.lengthscales))))

    def _half_sq_z(self) -> torch.Tensor:
        """`-||z_i||^2 / 2` of the scaled centres `(M,)`, the bias of `_cross_kernel`."""
        return self._Zs.square().sum(1).mul_(-0.5)

    def _scaled(self, X) -> torch.Tensor:
        return torch.as_tensor(np.asarray(X, np.float64).reshape(-1, self.n) / self.lengthscales)

    def mean(self, X, batch: int = 8192) -> np.ndarray:
        """Predictive mean at `(m, n)` states, `O(M n)` per state (no variance)."""
        Xs, hz = self._scaled(X), self._half_sq_z()
        out = [_cross_kernel(Xs[i:i + batch], self._Zs, hz, self.outputscale) @ self._a
               for i in range(0, Xs.shape[0], batch)]
        return torch.cat(out).numpy() if out else np.zeros(0)

    def mean_std(self, X, batch: int = 4096) -> tuple[np.ndarray, np.ndarray]:
        """Predictive mean and latent std at `(m, n)` states, in batches; returns two `(m,)` arrays."""
        Xs, hz = self._scaled(X), self._half_sq_z()
        mus, sds = [], []
        for i in range(0, Xs.shape[0], batch):
            Ks = _cross_kernel(Xs[i:i + batch], self._Zs, hz, self.outputscale)
            mus.append(Ks @ self._a)
            V = Ks @ self._W.T
            sds.append(torch.clamp(self.outputscale - V.square().sum(1), min=0.0).sqrt())
        if not mus:
            return np.zeros(0), np.zeros(0)
        return torch.cat(mus).numpy(), torch.cat(sds).numpy()

    def lcb(self, X, beta: float) -> np.ndarray:
        mu, sd = self.mean_std(X)
        return mu - beta * sd

    def cell_bounds(self, C, r, beta: float, basis=None, centre: bool = False, batch: int = 1024, **cheap):
        """Rigorous bounds of `mu - beta sigma` over cells; see `certroa.active.cell_bounds.lcb_cell_bounds`
        (`cheap`: its `gamma`, `hints`, `info`)."""
        from certroa.active.cell_bounds import lcb_cell_bounds

        return lcb_cell_bounds(self, C, r, beta, basis=basis, centre=centre, batch=batch, **cheap)

    # -- persistence ----------------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        """What a saved region stores: the data (and inducing states); `from_saved` redoes the solve."""
        out = {"gp_X": self.X, "gp_y": self.y, "gp_ls": self.lengthscales}
        if self.kind == "sparse":
            out["gp_Z"] = self.Z
        return out

    def params(self) -> dict:
        return {"outputscale": self.outputscale, "lengthscale": self.lengthscale, "alpha": self.alpha,
                "gp_kind": self.kind}

    @classmethod
    def from_saved(cls, params: dict, arrays: dict) -> "GPPosterior":
        ls = arrays.get("gp_ls", params["lengthscale"])
        if params.get("gp_kind", "exact") == "sparse":
            return cls.from_sparse(arrays["gp_X"], arrays["gp_y"], arrays["gp_Z"], params["outputscale"], ls,
                                   params["alpha"])
        return cls.from_data(arrays["gp_X"], arrays["gp_y"], params["outputscale"], ls, params["alpha"])
