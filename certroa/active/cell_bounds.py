"""Rigorous bounds of the LCB `mu(x) - beta sigma(x)` of a `GPPosterior` over a cell.

A cell is the ball `{c + B h : ||h|| <= r}` inside the affine plane through its centre c spanned by the
orthonormal columns of `B` `(n, k)` (a slice plane: k = 2, a ray: k = 1, the whole space: `B = I`).  An
axis square of the plane lies in the ball of its half-diagonal.  Notation: `z_i = (c - x_i)`, `p_i = B^T z_i`,
`u_i = ||z_i|| / l`, `u_lo = max(||z_i|| - r, 0) / l`, `u_hi = (||z_i|| + r) / l` (range of u over the cell).

mu, the smallest of three bounds of `|mu(c + Bh) - mu(c)|`:
  1. the issue's first-order bound `r sum_i |a_i| s2 exp(-1/2) / l` (`||grad k(., x_i)|| <= s2 exp(-1/2) / l`);
  2. third-order Taylor with the exact in-plane gradient `g = B^T grad mu(c)` and Hessian `H = B^T Hess mu(c) B`
     (they carry the cancellation of the alternating a_i): `r ||g|| + r^2/2 ||H||_2 + r^3/6 T`, with
     `T = sum_i |a_i| (s2 / l^3) exp(-u_lo^2/2) m(u_hi)`.  Along a unit direction the third derivative of
     `exp(-||z||^2/2)` is `exp(-||z||^2/2) (3t - t^3)`, `|t| <= ||z||`, and `m(u) = max_{|t|<=u} |3t - t^3|`
     (`3u - u^3` for u <= 1, 2 for 1 <= u <= 2, `u^3 - 3u` beyond) is increasing;
  3. RKHS: `||mu||_H ||phi(x) - phi(c)||`, `||mu||_H^2 = a^T K a`, `||phi(x) - phi(c)|| = d_k(r) =
     sqrt(2 s2 (1 - exp(-r^2 / 2l^2)))`.
sigma: `sigma(x) = ||M^(1/2) phi(x)||` in feature space with `0 <= M <= I`, so `|sigma(x) - sigma(c)|` is at most
  the posterior std of `f(x) - f(c)`, bounded by the smaller of
  1. the prior `d_k(r) <= sqrt(s2) r / l` (the issue's bound);
  2. `r sqrt(lambda_max(S)) + (sqrt 3 / 2) sqrt(s2) r^2 / l^2`, with `S = s2/l^2 I - G^T (K + alpha I)^-1 G`
     the exact posterior covariance of the in-plane gradient at c (`G_i = B^T grad_c k(c, x_i)`), from
     `phi(c + Bh) = phi(c) + Dphi(c) B h + R`,
     `||R||_H <= ||h||^2 / 2 sup ||D^2 phi[e, e]||_H = sqrt(3 s2) r^2 / (2 l^2)`
     (the fourth derivative of the SE kernel at 0 is `3 s2 / l^4`).

Any posterior of the form `mu = sum_i a_i k(., z_i)`, `sigma^2 = s2 - ||W k_Z||^2` with `0 <= M <= I`
(`certroa.active.posterior`: exact or projected onto inducing points): `x_i` above are its centres `z_i`, `L^-1`
its factor `W`, and `S = s2/l^2 I - G^T W^T W G`.

ARD (one length scale `l_d` per coordinate): in the scaled coordinates `x / l` the kernel is isotropic with unit
length scale.  A cell `{c + B h : ||h|| <= r}` maps to `{c/l + D B h}`, `D = diag(1/l)`, which lies in the ball of
radius `r sigma_max(D B)` of the plane spanned by the left singular vectors of `D B` (exact for a ray, k = 1).
The bounds above are taken there with `l = 1`.

Round-off: the posterior's `var_err` estimates the absolute error of the computed `sigma^2` (e.g. the computed
`L^-1` has relative error about `eps sqrt(kappa)`, `kappa <= 1 + M s2 / alpha`), which moves sigma by up to its
square root.  The slack subtracted from every lower bound (added to every upper bound) is
`beta sqrt(var_err) + 64 eps M s2 sum|a_i| + ROUNDOFF` (a 32-fold margin over those estimates, times M for the
accumulated sums); for an exact posterior at alpha = 1e-5, M = 1500, s2 = 0.3 it is about 6e-4.
"""

from __future__ import annotations

import numpy as np
import torch

ROUNDOFF = 1e-6
_EPS = np.finfo(np.float64).eps


def _m(u: torch.Tensor) -> torch.Tensor:
    """`max_{|t| <= u} |3t - t^3|`."""
    return torch.where(u <= 1, 3 * u - u**3, torch.where(u <= 2, torch.full_like(u, 2.0), u**3 - 3 * u))


def _sym_norm(H: torch.Tensor) -> torch.Tensor:
    """Spectral norm of a batch of symmetric `(b, k, k)` matrices."""
    return torch.linalg.eigvalsh(H).abs().amax(dim=-1)


def _scaled_cells(ls: np.ndarray, C: np.ndarray, r: np.ndarray, B: np.ndarray):
    """Cells of the original coordinates as balls of the scaled ones (module docstring, ARD)."""
    D = 1.0 / ls
    Cs = C / ls
    if B.ndim == 2:
        Us, sv, _ = np.linalg.svd(D[:, None] * B, full_matrices=False)
        return Cs, np.full(r.shape, sv[0]), Us
    Us, sv, _ = np.linalg.svd(D[None, :, None] * B, full_matrices=False)
    return Cs, sv[:, 0], Us


def lcb_cell_bounds(post, C, r, beta: float, basis=None, centre: bool = False, batch: int = 1024):
    """Bounds of `mu - beta sigma` over cells (module docstring).

    Args:
        post: a `GPPosterior`.
        C: `(m, n)` cell centres.  r: `(m,)` or scalar radii.
        basis: `(n, k)` orthonormal columns shared by all cells, `(m, n, k)` one per cell, or None (`I_n`).
        centre: also return the centre value `mu(c) - beta sigma(c)` and the slope estimate
            `||g|| + beta sqrt(lambda_max(S))` (for pruning heuristics, never for membership).
    Returns:
        `(lower, upper)` `(m,)`: `lower <= mu(x) - beta sigma(x) <= upper` on every cell; then
        `(centre_value, slope)` if asked.
    """
    n = post.n
    C = np.asarray(C, np.float64).reshape(-1, n)
    m = C.shape[0]
    r = np.broadcast_to(np.asarray(r, np.float64), (m,)).copy()
    B = np.eye(n) if basis is None else np.asarray(basis, np.float64)
    C, stretch, B = _scaled_cells(post.lengthscales, C, r, B)  # scaled radius = r * stretch
    C, B = torch.as_tensor(C), torch.as_tensor(B)
    stretch = torch.as_tensor(stretch)
    r = torch.as_tensor(r) * stretch
    per_cell = B.ndim == 3
    k = B.shape[-1]
    l, s2, X, a, Li = 1.0, post.outputscale, post._Zs, post._a, post._W
    first_global = float(post._abs_a.sum()) * s2 * np.exp(-0.5) / l
    M = X.shape[0]
    slack = beta * np.sqrt(post.var_err) + 64 * _EPS * M * s2 * float(post._abs_a.sum()) + ROUNDOFF
    out = [[], [], [], []]
    for i in range(0, m, batch):
        Ci, ri = C[i:i + batch], r[i:i + batch]
        Bi = B[i:i + batch] if per_cell else B
        D = torch.cdist(Ci, X)
        Ks = torch.exp(D.square().mul(-0.5 / l**2)).mul_(s2)
        mu = Ks @ a
        V = Ks @ Li.T
        sd = torch.sqrt(torch.clamp(s2 - V.square().sum(1), min=0.0))
        Z = Ci[:, None, :] - X[None]  # (b, M, n)
        P = torch.einsum("bmn,bnk->bmk", Z, Bi) if per_cell else Z @ Bi  # (b, M, k)
        w = Ks * a
        g = -torch.einsum("bm,bmk->bk", w, P) / l**2
        eye = torch.eye(k, dtype=torch.float64)
        H = torch.einsum("bm,bmi,bmj->bij", w, P, P) / l**4 - mu[:, None, None] * eye / l**2
        u_lo = (D - ri[:, None]).clamp_(min=0.0).div_(l)
        u_hi = (D + ri[:, None]).div_(l)
        T = (s2 / l**3) * ((torch.exp(-0.5 * u_lo.square()) * _m(u_hi)) @ post._abs_a)
        taylor = ri * g.norm(dim=1) + 0.5 * ri.square() * _sym_norm(H) + ri**3 / 6 * T
        dk = torch.sqrt(2 * s2 * (1 - torch.exp(-0.5 * ri.square() / l**2)))
        dmu = torch.minimum(torch.minimum(ri * first_global, taylor), post.rkhs_norm * dk)
        # posterior covariance of the in-plane gradient at c
        G = -(Ks[:, :, None] * P) / l**2  # (b, M, k)
        b, M = G.shape[0], G.shape[1]
        W = (Li @ G.permute(1, 0, 2).reshape(M, b * k)).reshape(M, b, k)  # L^-1 G in one product
        S = s2 / l**2 * torch.eye(k, dtype=torch.float64) - torch.einsum("mbi,mbj->bij", W, W)
        lam = torch.clamp(torch.linalg.eigvalsh(S).amax(dim=-1), min=0.0)
        dsig = torch.minimum(dk, ri * lam.sqrt() + 0.5 * np.sqrt(3 * s2) * ri.square() / l**2)
        out[0].append(mu - dmu - beta * (sd + dsig) - slack)
        out[1].append(mu + dmu - beta * torch.clamp(sd - dsig, min=0.0) + slack)
        out[2].append(mu - beta * sd)
        out[3].append((g.norm(dim=1) + beta * lam.sqrt()) * stretch[i:i + batch])  # per unit of the caller's r
    if m == 0:
        return (np.zeros(0),) * (4 if centre else 2)
    res = tuple(torch.cat(o).numpy() for o in out)
    return res if centre else res[:2]
