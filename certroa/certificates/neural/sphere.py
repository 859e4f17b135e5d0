"""Guaranteed lower bound of `min_{||x||_2 = R} V(x)` (paper eq. base), by branch and bound on boxes.

The sphere is covered by the axis boxes of a grid on `[-R, R]^n` that meet it (`min ||x|| <= R <= max ||x||`
over the box, with a relative slack); each box gets the rigorous `v_lo` of the candidate.  Boxes whose
`v_lo` is below `(1 - rtol) * u` are bisected, `u` the smallest V seen at sphere points (box centres
projected onto the sphere, an upper bound of the minimum).  The answer `min v_lo` over the cover is a
guaranteed lower bound, returned with the upper bound `u` so the gap is visible.

(A thin local version: the shared verifier module does not expose a sphere bound yet.)
"""

from __future__ import annotations

import numpy as np


def _meets_sphere(lo: np.ndarray, hi: np.ndarray, R: float) -> np.ndarray:
    near = np.sqrt(np.sum(np.clip(0.0, lo, hi) ** 2, axis=1))
    far = np.sqrt(np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2, axis=1))
    return (near * (1 - 1e-12) <= R) & (far * (1 + 1e-12) >= R)


def sphere_min_lower(candidate, R: float, rtol: float = 0.01, split: int = 4,
                     max_boxes: int = 400_000) -> tuple[float, float, int]:
    """`(lower, upper, boxes)`: `lower <= min_{||x|| = R} V <= upper`, with `boxes` examined.

    Args:
        candidate: anything with `value(X)` and `value_bounds(lo, hi)` or `cell_bounds(lo, hi)`.
        R: sphere radius.
        rtol: stop when `lower >= (1 - rtol) upper`.
        split: cells per axis of the initial grid.
        max_boxes: budget; the bound is still guaranteed when it runs out, only looser.
    """
    n = candidate.n
    bounds = getattr(candidate, "value_bounds", None) or (lambda a, b: (candidate.cell_bounds(a, b).v_lo, None))
    edges = np.linspace(-R, R, split + 1)
    idx = np.stack(np.meshgrid(*[np.arange(split)] * n, indexing="ij"), -1).reshape(-1, n)
    lo, hi = edges[idx], edges[idx + 1]
    keep = _meets_sphere(lo, hi, R)
    lo, hi = lo[keep], hi[keep]
    settled = np.inf  # min v_lo over boxes that need no further split
    upper, seen = np.inf, 0
    while lo.shape[0]:
        seen += lo.shape[0]
        vlo = bounds(lo, hi)[0]
        c = 0.5 * (lo + hi)
        nc = np.linalg.norm(c, axis=1)
        ok = nc > 0
        if ok.any():
            upper = min(upper, float(np.min(candidate.value(R * c[ok] / nc[ok, None]))))
        need = vlo < (1 - rtol) * upper
        if np.any(~need):
            settled = min(settled, float(np.min(vlo[~need])))
        if not need.any():
            break
        if seen + 2 * int(need.sum()) > max_boxes:
            settled = min(settled, float(np.min(vlo[need])))
            break
        lo, hi = lo[need], hi[need]
        ax = np.argmax(hi - lo, axis=1)
        r = np.arange(lo.shape[0])
        mid = 0.5 * (lo[r, ax] + hi[r, ax])
        lo2, hi1 = lo.copy(), hi.copy()
        hi1[r, ax] = mid
        lo2[r, ax] = mid
        lo, hi = np.concatenate([lo, lo2]), np.concatenate([hi1, hi])
        keep = _meets_sphere(lo, hi, R)
        lo, hi = lo[keep], hi[keep]
    return max(settled, 0.0), upper, seen
