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

Cheap decisions (`gamma` and `hints` given): the costly part of a cell is the posterior std and the gradient
covariance at its centre (`O(M^2)` each: products with the `(M, M)` factor `W`); the rest is `O(M n)`.  `hints`
are intervals, valid for the exact posterior, of `sigma(c)` and of `s(c) = sqrt(lambda_max(S(c)))` (the posterior
std of the in-plane directional derivative), e.g. from a parent cell or from the state the segment ends at,
carried over a distance d by

    |sigma(c') - sigma(c)| <= min(d_k(d), d s(c) + (sqrt 3 / 2) sqrt(s2) d^2),   |s(c') - s(c)| <= sqrt(3 s2) d

(the second: the posterior std of `D f(c) v - D f(c') v` is at most the prior one, `||D^2 phi|| d`; `widen`).
With them the bounds are taken at the ends of the intervals: when even the widest of them decides the cell
(lower `>= gamma`, upper `< gamma`, or lower `< gamma <= upper` for sure) the cell gets those looser bounds and no
`O(M^2)` work; only the other cells are computed in full.  The intervals cover the *computed* values too
(a margin `sqrt(var_err)` on each side), so a cell decided cheaply is decided as the full computation decides it:
the readout's answers are those of the full rule.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

ROUNDOFF = 1e-6
_EPS = np.finfo(np.float64).eps


def _m(u: torch.Tensor) -> torch.Tensor:
    """`max_{|t| <= u} |3t - t^3|` (one cube, no temporaries beyond two)."""
    t = u * u * u - 3 * u
    return torch.where(u <= 1, -t, torch.where(u <= 2, 2.0, t))


def _sym_norm(H: torch.Tensor) -> torch.Tensor:
    """Spectral norm of a batch of symmetric `(b, k, k)` matrices."""
    return torch.linalg.eigvalsh(H).abs().amax(dim=-1)


def _scaled_cells(ls: np.ndarray, C: np.ndarray, r: np.ndarray, B: np.ndarray):
    """Cells of the original coordinates as balls of the scaled ones (module docstring, ARD): `(C / l, stretch,
    U)`, `U` the left singular vectors of `D B` and `stretch` its largest singular value (a ray: `D b / ||D b||`
    and `||D b||`, without an SVD)."""
    D = 1.0 / ls
    Cs = C / ls
    DB = D[:, None] * B if B.ndim == 2 else D[None, :, None] * B
    if DB.shape[-1] == 1:
        sv = np.linalg.norm(DB[..., 0], axis=-1)
        return Cs, np.broadcast_to(sv, r.shape).copy(), DB / np.expand_dims(sv, (-1, -2))
    Us, sv, _ = np.linalg.svd(DB, full_matrices=False)
    return Cs, np.broadcast_to(sv[..., 0], r.shape).copy(), Us


class CentreBounds(NamedTuple):
    """Intervals at `(m,)` cell centres, valid for the exact posterior (module docstring, cheap decisions):
    `sd_lo <= sigma(c) <= sd_hi`, `sl_lo <= s(c) <= sl_hi`, `s(c)` the posterior std of the in-plane directional
    derivative in the scaled coordinates (`sqrt(lambda_max(S))`)."""

    sd_lo: np.ndarray
    sd_hi: np.ndarray
    sl_lo: np.ndarray
    sl_hi: np.ndarray

    @classmethod
    def unknown(cls, m: int, s2: float) -> "CentreBounds":
        """Nothing known beyond the prior: `0 <= sigma, s <= sqrt(s2)`."""
        z, top = np.zeros(m), np.full(m, np.sqrt(s2))
        return cls(z, top, z.copy(), top.copy())

    @classmethod
    def around(cls, sd: np.ndarray, err: float, s2: float) -> "CentreBounds":
        """At states whose std was computed as `sd` (absolute round-off at most `err`); s unknown."""
        sd = np.asarray(sd, np.float64)
        top = np.sqrt(s2)
        return cls(np.maximum(sd - err, 0.0), np.minimum(sd + err, top), np.zeros(sd.shape), np.full(sd.shape, top))

    def take(self, idx) -> "CentreBounds":
        return CentreBounds(*(v[idx] for v in self))

    def widen(self, d: np.ndarray, s2: float) -> "CentreBounds":
        """The intervals at states a scaled distance `d` `(m,)` away, along a direction of the cell's plane
        (module docstring); a relative 1e-12 covers the round-off of this arithmetic."""
        d = np.asarray(d, np.float64)
        top = np.sqrt(s2)
        dk = np.sqrt(2 * s2 * -np.expm1(-0.5 * d**2))
        dsd = np.minimum(dk, d * self.sl_hi + 0.5 * np.sqrt(3 * s2) * d**2) * (1 + 1e-12) + 1e-15
        dsl = np.sqrt(3 * s2) * d * (1 + 1e-12) + 1e-15
        return CentreBounds(np.maximum(self.sd_lo - dsd, 0.0), np.minimum(self.sd_hi + dsd, top),
                            np.maximum(self.sl_lo - dsl, 0.0), np.minimum(self.sl_hi + dsl, top))


def round_off(post) -> float:
    """Absolute round-off allowed for a computed sigma or s (the square root of the posterior's `var_err`)."""
    return float(np.sqrt(post.var_err)) + 1e-12


def _decide(lo, hi, todo, mu, dmu, dk, r, rem, sd_lo, sd_hi, sl_lo, sl_hi, beta, slack, gamma):
    """Cheap decisions of the cells `todo` (module docstring) from intervals of the computed sigma and s at
    their centres (`(len(todo),)` tensors): a decided cell gets the bounds at the interval ends, `(lo_min,
    hi_max)`, written into `lo`, `hi`; returns the cells still undecided."""
    mu, dmu, dk, r, rem = mu[todo], dmu[todo], dk[todo], r[todo], rem[todo]
    dsig_hi = torch.minimum(dk, r * sl_hi + rem)
    dsig_lo = torch.minimum(dk, r * sl_lo + rem)
    lo_min = mu - dmu - beta * (sd_hi + dsig_hi) - slack
    lo_max = mu - dmu - beta * (sd_lo + dsig_lo) - slack
    hi_max = mu + dmu - beta * torch.clamp(sd_lo - dsig_hi, min=0.0) + slack
    hi_min = mu + dmu - beta * torch.clamp(sd_hi - dsig_lo, min=0.0) + slack
    decided = (lo_min >= gamma) | (hi_max < gamma) | ((lo_max < gamma) & (hi_min >= gamma))
    lo[todo[decided]], hi[todo[decided]] = lo_min[decided], hi_max[decided]
    return todo[~decided]


def lcb_cell_bounds(post, C, r, beta: float, basis=None, centre: bool = False, batch: int = 1024,
                    gamma: float | None = None, hints: CentreBounds | None = None, info: bool = False):
    """Bounds of `mu - beta sigma` over cells (module docstring).

    Args:
        post: a `GPPosterior`.
        C: `(m, n)` cell centres.  r: `(m,)` or scalar radii.
        basis: `(n, k)` orthonormal columns shared by all cells, `(m, n, k)` one per cell, or None (`I_n`).
        centre: also return the centre value `mu(c) - beta sigma(c)` and the slope estimate
            `||g|| + beta sqrt(lambda_max(S))` (for pruning heuristics, never for membership; no cheap decisions).
        gamma, hints: the level the caller compares with and `CentreBounds` at the centres: cells these decide
            get looser bounds that decide them the same way, without the `O(M^2)` work (module docstring).
        info: also return `CentreBounds` at the centres (computed values +- round-off, or the hints) and the
            `(m,)` stretch (scaled radius / r), for the caller's next cells.
    Returns:
        `(lower, upper)` `(m,)`: `lower <= mu(x) - beta sigma(x) <= upper` on every cell; then
        `(centre_value, slope)` if `centre`; then `(CentreBounds, stretch)` if `info`.
    """
    n = post.n
    C = np.asarray(C, np.float64).reshape(-1, n)
    m = C.shape[0]
    r = np.broadcast_to(np.asarray(r, np.float64), (m,)).copy()
    B = np.eye(n) if basis is None else np.asarray(basis, np.float64)
    C, stretch_np, B = _scaled_cells(post.lengthscales, C, r, B)  # scaled radius = r * stretch
    C, B = torch.as_tensor(C), torch.as_tensor(B)
    stretch = torch.as_tensor(stretch_np)
    r = torch.as_tensor(r) * stretch
    per_cell = B.ndim == 3
    k = B.shape[-1]
    s2, X, a, Li = post.outputscale, post._Zs, post._a, post._W
    first_global = float(post._abs_a.sum()) * s2 * np.exp(-0.5)
    M = X.shape[0]
    slack = beta * np.sqrt(post.var_err) + 64 * _EPS * M * s2 * float(post._abs_a.sum()) + ROUNDOFF
    cheap = hints is not None and gamma is not None and not centre
    err = round_off(post)
    XB = None if per_cell else X @ B  # (M, k)
    eye = torch.eye(k, dtype=torch.float64)
    lows, highs, cvals, slopes = [], [], [], []
    sd_all, sl_all = np.zeros(m), np.zeros(m)
    exact = np.zeros(m, dtype=bool)
    for i in range(0, m, batch):
        Ci, ri = C[i:i + batch], r[i:i + batch]
        Bi = B[i:i + batch] if per_cell else B
        D = torch.cdist(Ci, X)
        Ks = torch.exp(D.square().mul(-0.5)).mul_(s2)
        mu = Ks @ a
        # P = B^T (c - x_i): (b, M, k), from the (b, k) and (M, k) projections (never the (b, M, n) differences)
        if per_cell and k == 1:  # a ray per cell (the readout's segments): one (b, n) x (n, M) product
            b1 = Bi[:, :, 0]
            P = ((Ci * b1).sum(1)[:, None] - b1 @ X.T)[:, :, None]
        elif per_cell:
            P = torch.einsum("bn,bnk->bk", Ci, Bi)[:, None, :] - torch.einsum("mn,bnk->bmk", X, Bi)
        else:
            P = (Ci @ Bi)[:, None, :] - XB[None]
        w = Ks * a
        if k == 1:
            wp = w * P[..., 0]
            g = -wp.sum(1, keepdim=True)
            Hn = ((wp * P[..., 0]).sum(1) - mu).abs()
        else:
            g = -torch.einsum("bm,bmk->bk", w, P)
            Hn = _sym_norm(torch.einsum("bm,bmi,bmj->bij", w, P, P) - mu[:, None, None] * eye)
        u_lo = (D - ri[:, None]).clamp_(min=0.0)
        T = s2 * ((torch.exp(u_lo.square_().mul_(-0.5)) * _m(D.add_(ri[:, None]))) @ post._abs_a)
        gn = g.norm(dim=1)
        taylor = ri * gn + 0.5 * ri.square() * Hn + ri**3 / 6 * T
        dk = torch.sqrt(2 * s2 * (1 - torch.exp(-0.5 * ri.square())))
        dmu = torch.minimum(torch.minimum(ri * first_global, taylor), post.rkhs_norm * dk)
        rem = 0.5 * np.sqrt(3 * s2) * ri.square()
        lo, hi = torch.empty_like(mu), torch.empty_like(mu)
        todo = torch.arange(mu.shape[0])
        if cheap:  # stage 1: sigma and s from the hints
            h = hints.take(slice(i, i + batch))
            sd_lo, sd_hi = torch.as_tensor(h.sd_lo - err).clamp_(min=0.0), torch.as_tensor(h.sd_hi + err)
            sl_lo, sl_hi = torch.as_tensor(h.sl_lo - err).clamp_(min=0.0), torch.as_tensor(h.sl_hi + err)
            todo = _decide(lo, hi, todo, mu, dmu, dk, ri, rem, sd_lo, sd_hi, sl_lo, sl_hi, beta, slack, gamma)
        if todo.numel():  # stage 2: sigma(c) and the posterior covariance of the in-plane gradient, one product
            Kf, G = Ks[todo], -(Ks[todo][:, :, None] * P[todo])  # (b', M), (b', M, k)
            bf = Kf.shape[0]
            V = torch.cat([Kf, G.permute(0, 2, 1).reshape(bf * k, M)]) @ Li.T
            sd = torch.sqrt(torch.clamp(s2 - V[:bf].square().sum(1), min=0.0))
            WG = V[bf:].reshape(bf, k, -1)
            S = s2 * eye - WG @ WG.transpose(1, 2)
            lam = torch.clamp(S[:, 0, 0] if k == 1 else torch.linalg.eigvalsh(S).amax(dim=-1), min=0.0)
            rf = ri[todo]
            dsig = torch.minimum(dk[todo], rf * lam.sqrt() + rem[todo])
            lo[todo] = mu[todo] - dmu[todo] - beta * (sd + dsig) - slack
            hi[todo] = mu[todo] + dmu[todo] - beta * torch.clamp(sd - dsig, min=0.0) + slack
            idx = i + todo.numpy()
            sd_all[idx], sl_all[idx], exact[idx] = sd.numpy(), lam.sqrt().numpy(), True
            if centre:
                cvals.append(mu - beta * sd)
                slopes.append((gn + beta * lam.sqrt()) * stretch[i:i + batch])  # per unit of the caller's r
        lows.append(lo)
        highs.append(hi)
    if m == 0:
        res = (np.zeros(0), np.zeros(0)) + ((np.zeros(0),) * 2 if centre else ())
        return res + ((CentreBounds.unknown(0, s2), np.zeros(0)) if info else ())
    res = (torch.cat(lows).numpy(), torch.cat(highs).numpy())
    if centre:
        res += (torch.cat(cvals).numpy(), torch.cat(slopes).numpy())
    if info:
        top = np.sqrt(s2)
        known = hints if cheap else CentreBounds.unknown(m, s2)
        cb = CentreBounds(*(np.where(exact, np.clip(v + sign * err, 0.0, top), h)
                            for v, sign, h in ((sd_all, -1, known.sd_lo), (sd_all, 1, known.sd_hi),
                                               (sl_all, -1, known.sl_lo), (sl_all, 1, known.sl_hi))))
        res += (cb, stretch_np)
    return res
