"""Outward-rounded midpoint-radius matrix products and the enclosed inverse of a nearly orthogonal matrix.

A midpoint-radius quantity `(c, r)` stands for every real matrix `X` with `|X - c| <= r` entrywise.  For a float
dot product of length k (any summation order, FMA or not) `|fl(x.y) - x.y| <= gamma_k |x|.|y|` with
`gamma_k = k u / (1 - k u)`, `u = 2^-53` (Higham, *Accuracy and Stability of Numerical Algorithms*, 3.1), so

    (C1 + [-R1, R1]) (C2 + [-R2, R2])  in  fl(C1 C2) +- [ |C1| R2 + R1 (|C2| + R2) + gamma_k |C1| |C2| ],

and the radius, itself computed in round-to-nearest, is inflated by `(1 + 4 gamma_{k+2})` plus an underflow term
(Rump, *Fast and parallel interval arithmetic*, BIT 39, 1999).  Why by hand: no maintained vectorised interval
linear-algebra package for numpy exists on PyPI (the interval packages are scalar).

Inverse of a float matrix Q that is orthogonal up to round-off (`orthogonal_inverse`): with `Q^T Q = I + E`
(E enclosed by the product above) and `delta >= ||E||_inf`, `delta < 1`,

    Q^-1 = (I + E)^-1 Q^T = (I + F) Q^T,  ||F||_inf <= delta / (1 - delta) = eps,
    |Q^-1 - Q^T|_ij <= eps max_k |Q_jk|,

so `Q^T +- eps max_k |Q_jk|` encloses the exact inverse (a float `Q^T` alone does not).
"""

from __future__ import annotations

import numpy as np

from certroa.systems.interval import Interval, round_down, round_up

_down, _up = round_down, round_up  # short names for the formulas below

U = 2.0**-53
TINY = 1e-300


def gamma(k: int) -> float:
    return k * U / (1.0 - k * U)


def midrad(iv: Interval) -> tuple[np.ndarray, np.ndarray]:
    """`(c, r)` with `[lo, hi]` inside `c +- r`."""
    c = 0.5 * (iv.lo + iv.hi)
    return c, _up(np.maximum(iv.hi - c, c - iv.lo))


def to_interval(c: np.ndarray, r: np.ndarray) -> Interval:
    """The interval `[c - r, c + r]`, rounded outward."""
    return Interval(_down(c - r), _up(c + r))


def matmul(C1: np.ndarray, R1: np.ndarray | None, C2: np.ndarray, R2: np.ndarray | None):
    """`(c, r)` enclosing every product `X1 X2`, `|X1 - C1| <= R1`, `|X2 - C2| <= R2` (None: exact point matrix).

    Shapes as `np.matmul`: `(..., p, k) @ (..., k, q)`.
    """
    k = C1.shape[-1]
    g = gamma(k)
    c = np.matmul(C1, C2)
    a1, a2 = np.abs(C1), np.abs(C2)
    rad = g * np.matmul(a1, a2)
    if R2 is not None:
        rad = rad + np.matmul(a1, R2)
    if R1 is not None:
        rad = rad + np.matmul(R1, a2 if R2 is None else a2 + R2)
    return c, rad * (1.0 + 4.0 * gamma(k + 2)) + k * TINY


def matvec(C1: np.ndarray, R1: np.ndarray | None, c2: np.ndarray, r2: np.ndarray | None):
    """`(c, r)` enclosing `X v` for `X` in `C1 +- R1` `(m, p, k)` and `v` in `c2 +- r2` `(m, k)`."""
    c, r = matmul(C1, R1, c2[..., None], None if r2 is None else r2[..., None])
    return c[..., 0], r[..., 0]


def absmatvec_up(A: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Upper bound `(m, k)` of `|A| u` for `A` `(m, k, n)` and non-negative `u` `(m, n)`."""
    n = u.shape[-1]
    return np.matmul(np.abs(A), u[..., None])[..., 0] * (1.0 + 4.0 * gamma(n + 2)) + (n + 1) * TINY


def norm2_up(v: np.ndarray) -> np.ndarray:
    """Upper bound of the 2-norm of each row `(m, n) -> (m,)` (or last axis).

    Rows whose largest entry is below 1/2 are first scaled up by a power of two, `u = v 2^-e` (exact: no rounding
    scaling up), so their squares cannot underflow (|v| ~ 1e-200 would square to 0); the bound of `u` is scaled
    back by `2^e`, exact unless the result is subnormal, where the loss (< 2^-1074) is covered by the `TINY` added."""
    n = v.shape[-1]
    v = np.asarray(v, dtype=float)
    _, e = np.frexp(np.max(np.abs(v), axis=-1))
    e = np.minimum(e, 0)                                            # only scale up (scaling down could round)
    u = np.ldexp(v, -e[..., None])
    return np.ldexp(_up(np.sqrt(np.sum(u * u, axis=-1) * (1.0 + gamma(n + 2))), 2), e) + TINY


def spectral_norm_up(Mc: np.ndarray, Mr: np.ndarray | None) -> np.ndarray:
    """`(m,)` upper bound of `||M||_2` over every `M` with `|M - Mc| <= Mr` (`(m, n, n)`).

    `||M||_2 <= ||Mc||_2 + ||Mr||_F`, and `||Mc||_2^2 = lambda_max(S)`, `S = Mc^T Mc`, enclosed as `Sc +- Sr`.  With
    the float eigen-decomposition `S V ~ V diag(l)`, residual `R = S V - V diag(l)` and `delta >= ||V^T V - I||_F
    < 1/2`, V is invertible with `||V^-1||_2 <= (1 - delta)^-1/2`, `kappa(V) <= ((1 + delta) / (1 - delta))^1/2`, and
    by Bauer-Fike (`S = V diag(l) V^-1 + R V^-1`) every eigenvalue of S lies within
    `kappa(V) ||R||_F ||V^-1||_2` of some `l_i`."""
    Sc, Sr = matmul(np.swapaxes(Mc, -1, -2), None, Mc, None)
    lam, V = np.linalg.eigh(Sc)
    RV, RVr = matmul(Sc, Sr, V, None)
    Vl = V * lam[:, None, :]
    Vlr = np.abs(Vl) * U + TINY                                    # the float products V_ij l_j
    R = np.abs(RV - Vl) * (1.0 + 2.0 * U) + RVr + Vlr
    G, Gr = matmul(np.swapaxes(V, -1, -2), None, V, None)
    delta = norm2_up((np.abs(G - np.eye(V.shape[-1])) * (1.0 + 2.0 * U) + Gr).reshape(G.shape[0], -1))
    bad = ~(delta < 0.5)                                            # V not near orthogonal (never seen): no bound
    delta = np.where(bad, 0.0, delta)
    scale = np.where(bad, np.inf, _up(np.sqrt((1.0 + delta) / (1.0 - delta)) / np.sqrt(1.0 - delta), 4))
    lam_max = _up(lam[:, -1] + scale * norm2_up(R.reshape(R.shape[0], -1)), 2)
    out = _up(np.sqrt(np.maximum(lam_max, 0.0)), 2)
    if Mr is not None:
        out = _up(out + norm2_up(Mr.reshape(Mr.shape[0], -1)))
    return out


def form_up(A: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Upper bound `(m, k)` of `sum_jl A_ijl u_j v_l` for non-negative `A` `(m, k, n, n)`, `u`, `v` `(m, n)`.

    All terms are non-negative, so the float sum of the `n^2` products is below the exact one by at most
    `gamma_{n^2+2}` relatively (plus underflow); the result is inflated by that."""
    n = u.shape[-1]
    inner = np.matmul(A, v[:, None, :, None])[..., 0]           # (m, k, n): sum_l A_ijl v_l
    out = np.sum(inner * u[:, None, :], axis=-1)
    return out * (1.0 + 4.0 * gamma(n * n + 4)) + (n * n + 2) * TINY


def quadratic(Q: np.ndarray, c: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`(qc, qr)` `(m, k)` enclosing `Q[x, x] / 2 = sum_jl Q_ijl x_j x_l / 2` for every `x` in `c +- r`
    (`Q` `(m, k, n, n)` float).

    With `x = c + u`, `|u| <= r`: `Q[x, x] - Q[c, c] = Q[c, u] + Q[u, c] + Q[u, u]`, whose size is at most
    `|Q|[a, a] - |Q|[|c|, |c|] <= |Q|[a, a]`, `a = |c| + r`; the float `Q[c, c]` errs by at most
    `gamma_{2n+2} |Q|[|c|, |c|] <= gamma_{2n+2} |Q|[a, a]`.  (The offsets r0 of a box from its midpoint have
    `c ~ 0`, so little is lost.)"""
    n = c.shape[-1]
    qc = 0.5 * np.sum(np.matmul(Q, c[:, None, :, None])[..., 0] * c[:, None, :], axis=-1)
    a = _up(np.abs(c) + r)
    return qc, _up(0.5 * form_up(np.abs(Q), a, a) * (1.0 + gamma(2 * n + 2)) * (1.0 + 4.0 * U), 2) + TINY


def add(c1, r1, c2, r2):
    """`(c, r)` enclosing the sum of two midpoint-radius quantities."""
    c = c1 + c2
    return c, (r1 + r2 + U * np.abs(c)) * (1.0 + 4.0 * U) + TINY


def inverse_enclosure(B: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`(c, r, ok)`: the exact inverse of each float matrix `B` `(m, n, n)` lies in `c +- r`, given an approximate
    inverse `M` (float), where `ok` (`(m,)`: `||M B - I||_inf < 1/2`).

    With `M B = I + E`, `delta >= ||E||_inf < 1`: `B^-1 = (I + E)^-1 M = (I + F) M`, `||F||_inf <= delta / (1 -
    delta) = eps`, so `|B^-1 - M|_ij <= eps max_k |M_kj|` (a Krawczyk-style bound; for an orthogonal B, `M = B^T`
    and E is `Q^T Q - I`, the module docstring)."""
    n = B.shape[-1]
    G, Gr = matmul(M, None, B, None)
    E = np.abs(G - np.eye(n)) * (1.0 + 2.0 * U) + Gr   # |fl(g - 1) - (g - 1)| <= u |g - 1|
    delta = _up(np.sum(E, axis=-1).max(axis=-1) * (1.0 + gamma(n + 1)), 2)
    ok = delta < 0.5
    eps = _up(delta / (1.0 - np.minimum(delta, 0.5)), 4)
    col_max = np.abs(M).max(axis=-2)                    # (m, n): max_k |M_kj| for column j
    r = _up(eps[:, None, None] * col_max[:, None, :], 2) + TINY
    return M.copy(), np.broadcast_to(r, B.shape).copy(), ok


def orthogonal_inverse(Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`inverse_enclosure(Q, Q^T)` for a float matrix Q that is orthogonal up to round-off."""
    return inverse_enclosure(Q, np.swapaxes(Q, -1, -2))
