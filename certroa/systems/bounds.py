"""Rigorous bounds of f, Df and D2f over boxes and balls (never sampled).

All bounds come from the interval enclosures of the CasADi graph (`System.*_interval`):

* `sup ||f(x)||_2  <= || (max(|lo_i|, |hi_i|))_i ||_2`
* `sup ||Df(x)||_2 <= || |Df|_max ||_2`, because `||A||_2 <= || |A| ||_2` and the spectral norm of a
  non-negative matrix is monotone in its entries (Perron-Frobenius);
* `sup ||D2f(x)[u, v]||_2 <= sqrt(sum_k || |H_k|_max ||_2^2) ||u|| ||v||`, H_k the Hessian of f_k.

Spectral norms of the (exact, non-negative) bound matrices are computed by LAPACK and inflated by a
relative `1e-12` plus `n * eps` to cover its backward error.  A ball is enclosed by boxes: its
bounding box, or a `split`-per-axis grid of sub-boxes that meet the ball (tighter, still rigorous).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certroa.systems.system import System

_SVD_SLACK = 1e-12


def _spectral_upper(A: np.ndarray) -> np.ndarray:
    """Upper bound on `||A_k||_2` for a stack `(m, p, q)` of non-negative matrices."""
    if A.shape[0] == 0:
        return np.zeros(0)
    s = np.linalg.norm(A, ord=2, axis=(1, 2))
    fro = np.sqrt(np.sum(A * A, axis=(1, 2)))
    return np.minimum(s * (1 + _SVD_SLACK) + A.shape[1] * np.finfo(float).eps * fro, fro * (1 + 1e-15))


def f_norm(system: System, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """`(m,)` upper bounds of `sup ||f||_2` over each box `[lo_k, hi_k]`."""
    a, b = system.f_interval(lo, hi)
    mag = np.maximum(np.abs(a), np.abs(b))
    return np.sqrt(np.sum(mag * mag, axis=1)) * (1 + 1e-15)


def jac_norm(system: System, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """`(m,)` upper bounds of `sup ||Df||_2` (spectral norm) over each box."""
    a, b = system.jacobian_interval(lo, hi)
    return _spectral_upper(np.maximum(np.abs(a), np.abs(b)))


def hess_norm(system: System, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """`(m,)` upper bounds of `sup ||D2f||` as a bilinear map (`||D2f[u,v]|| <= B ||u|| ||v||`)."""
    a, b = system.hessian_interval(lo, hi)
    mag = np.maximum(np.abs(a), np.abs(b))  # (m, n, n, n)
    m, n = mag.shape[0], mag.shape[1]
    per_row = _spectral_upper(mag.reshape(m * n, n, n)).reshape(m, n)
    return np.sqrt(np.sum(per_row**2, axis=1)) * (1 + 1e-15)


@dataclass(frozen=True)
class Bounds:
    """Guaranteed suprema over a region: `f = sup||f||_2`, `df = sup||Df||_2`, `d2f = sup||D2f||`."""

    f: float
    df: float
    d2f: float
    region: str


def ball_boxes(n: int, radius: float, split: int = 1, center: np.ndarray | None = None):
    """Sub-boxes `(lo, hi)` (each `(k, n)`) of a `split`^n grid on the ball's bounding box that meet the ball."""
    c = np.zeros(n) if center is None else np.asarray(center, float)
    edges = np.linspace(-radius, radius, split + 1)
    idx = np.stack(np.meshgrid(*[np.arange(split)] * n, indexing="ij"), -1).reshape(-1, n)
    lo, hi = edges[idx], edges[idx + 1]
    nearest = np.clip(0.0, lo, hi)
    keep = np.sum(nearest**2, axis=1) <= radius**2
    return lo[keep] + c, hi[keep] + c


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
