"""Rigorous bounds of f, Df and D2f over boxes and balls (never sampled).

All bounds come from the interval enclosures of the CasADi graph (`System.*_interval`):

* `sup ||f(x)||_2  <= || (max(|lo_i|, |hi_i|))_i ||_2`
* `sup ||Df(x)||_2 <= || |Df|_max ||_2`, because `||A||_2 <= || |A| ||_2` and the spectral norm of a
  non-negative matrix is monotone in its entries (Perron-Frobenius);
* `sup ||D2f(x)[u, v]||_2 <= sqrt(sum_k || |H_k|_max ||_2^2) ||u|| ||v||`, H_k the Hessian of f_k.

Spectral norms of the (exact, non-negative) bound matrices are computed by LAPACK and inflated by a
relative `1e-12` plus `n * eps` to cover its backward error.  A ball is enclosed by boxes: its
bounding box, or a `split`-per-axis grid of sub-boxes that meet the ball (tighter, still rigorous).

A non-finite enclosure (an interval replay that overflowed, or NaN: "no bound", see `systems.interval`) gives the
bound `inf`, never a number: every consumer then fails to prove anything with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certroa.systems.interval import Interval, round_down, round_up
from certroa.systems.system import System

_SVD_SLACK = 1e-12


def _sum_slack(k: int) -> float:
    """Factor covering the round-off of `sqrt(sum of k squares)`: at most `(k/2 + 1)` units of 2^-53 (squares,
    recursive sum, sqrt), taken as `(k + 4) eps`."""
    return 1.0 + (k + 4) * np.finfo(float).eps


def _underflow(k: int) -> float:
    """Absolute slack for squares that underflow: terms below 2^-511 lose their square, together at most
    `sqrt(k) 2^-511` of the norm."""
    return float(np.sqrt(k)) * 2.0**-510


def _finite_or_inf(b: np.ndarray) -> np.ndarray:
    """NaN and inf bounds become inf (no bound); finite ones are kept."""
    return np.where(np.isfinite(b), b, np.inf)


def spectral_upper(A: np.ndarray) -> np.ndarray:
    """Upper bound on `||A_k||_2` for a stack `(m, p, q)` of non-negative matrices (inf where A_k is not finite)."""
    out = np.full(A.shape[0], np.inf)
    ok = np.all(np.isfinite(A), axis=(1, 2))
    if not np.any(ok):
        return out
    F = A[ok]
    s = np.linalg.norm(F, ord=2, axis=(1, 2))
    with np.errstate(over="ignore"):
        fro = np.sqrt(np.sum(F * F, axis=(1, 2)))
        k = F.shape[1] * F.shape[2]
        out[ok] = np.minimum(s * (1 + _SVD_SLACK) + F.shape[1] * np.finfo(float).eps * fro,
                             fro * _sum_slack(k)) + _underflow(k)
    return _finite_or_inf(out)


def f_norm(system: System, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """`(m,)` upper bounds of `sup ||f||_2` over each box `[lo_k, hi_k]`."""
    a, b = system.f_interval(lo, hi)
    mag = np.maximum(np.abs(a), np.abs(b))
    with np.errstate(over="ignore", invalid="ignore"):
        return _finite_or_inf(np.sqrt(np.sum(mag * mag, axis=1)) * _sum_slack(mag.shape[1]) + _underflow(mag.shape[1]))


def jac_norm(system: System, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """`(m,)` upper bounds of `sup ||Df||_2` (spectral norm) over each box."""
    a, b = system.jacobian_interval(lo, hi)
    return spectral_upper(np.maximum(np.abs(a), np.abs(b)))


def hess_norm(system: System, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """`(m,)` upper bounds of `sup ||D2f||` as a bilinear map (`||D2f[u,v]|| <= B ||u|| ||v||`)."""
    a, b = system.hessian_interval(lo, hi)
    mag = np.maximum(np.abs(a), np.abs(b))  # (m, n, n, n)
    m, n = mag.shape[0], mag.shape[1]
    per_row = spectral_upper(mag.reshape(m * n, n, n)).reshape(m, n)
    with np.errstate(over="ignore", invalid="ignore"):
        return _finite_or_inf(np.sqrt(np.sum(per_row**2, axis=1)) * _sum_slack(n) + _underflow(n))


def offset_norm(system: System, A: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """`(m,)` upper bounds of `sup ||Df(x) - A||_2` over each box, for a float `(n, n)` matrix A (e.g. the float
    Jacobian `System.A`, which differs from the exact `Df(0)` by round-off)."""
    a, b = system.jacobian_interval(lo, hi)
    return spectral_upper((Interval(a, b) - Interval(np.asarray(A, float)[None])).mag)


@dataclass(frozen=True)
class Bounds:
    """Guaranteed suprema over a region: `f = sup||f||_2`, `df = sup||Df||_2`, `d2f = sup||D2f||`."""

    f: float
    df: float
    d2f: float
    region: str


def ball_boxes(n: int, radius: float, split: int = 1, center: np.ndarray | None = None):
    """Sub-boxes `(lo, hi)` (each `(k, n)`) of a `split`^n grid on the ball's bounding box that meet the ball (every
    box that meets it in exact arithmetic; shifted to a centre with outward rounding, so their union covers the exact
    closed ball)."""
    c = np.zeros(n) if center is None else np.asarray(center, float)
    edges = np.linspace(-radius, radius, split + 1)
    idx = np.stack(np.meshgrid(*[np.arange(split)] * n, indexing="ij"), -1).reshape(-1, n)
    lo, hi = edges[idx], edges[idx + 1]
    nearest = np.clip(0.0, lo, hi)
    # a box that meets the ball in exact arithmetic must not be dropped by the rounding of the squares: the float
    # sum may exceed the float r^2 by a few ulps where the box only touches the sphere
    keep = np.sum(nearest**2, axis=1) <= radius**2 * _sum_slack(n)
    if center is None:
        return lo[keep], hi[keep]
    return round_down(lo[keep] + c), round_up(hi[keep] + c)  # fl(e + c) may lie inside the exact e + c


def bounds_box(system: System, lo, hi) -> Bounds:
    """Bounds over the box `[lo, hi]` (each `(n,)`)."""
    lo, hi = np.atleast_2d(np.asarray(lo, float)), np.atleast_2d(np.asarray(hi, float))
    return Bounds(float(f_norm(system, lo, hi).max()), float(jac_norm(system, lo, hi).max()),
                  float(hess_norm(system, lo, hi).max()), region=f"box {lo[0].tolist()} .. {hi[0].tolist()}")


def bounds_ball(system: System, radius: float, split: int | None = None, center=None) -> Bounds:
    """Bounds over the closed l2 ball of `radius` (around `center`, default the SEP)."""
    if split is None:
        split = max(1, int(round((4096) ** (1 / system.n))))  # about 4096 sub-boxes whatever n
        if split ** system.n > 8192:  # rounding up overshoots in high dimension (n = 18: 2^18 boxes)
            split -= 1
    lo, hi = ball_boxes(system.n, radius, split, center)
    return Bounds(float(f_norm(system, lo, hi).max()), float(jac_norm(system, lo, hi).max()),
                  float(hess_norm(system, lo, hi).max()), region=f"ball r={radius}")


def bounds_window(system: System, window: float | None = None) -> Bounds:
    """Bounds over the case's evaluation hypercube `[-w, w]^n`."""
    w = system.evaluation.window if window is None else window
    return bounds_box(system, -w * np.ones(system.n), w * np.ones(system.n))
