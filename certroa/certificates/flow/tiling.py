"""`TilingTarget`: the proven cells of the window tree as ONE set, so an enclosure may straddle several of them.

`BoxTarget` (chaining) accepts an enclosure only inside a single proven box; near the boundary of the proven part
of the window tree the enclosures of equally sized neighbours never fit in one box.  The cells of the window
tree are dyadic cells of the regular grid of `N = box_grid * 2^box_depth` cells per axis on `[-w, w]^n`
(pitch `d = 2w / N`).  This target keeps an occupancy array of those finest cells (True: the cell lies in a
proven box) with its summed-area table, and accepts an enclosure whose box hull H lies in a block of occupied
cells.

Why it is sound.  Every face of a tree cell is either an edge of the root grid (`np.linspace`, shared by both
neighbours) or the midpoint `0.5 (lo + hi)` computed once where its ancestor was split and copied unchanged into
every descendant on either side (`cells.children`, `cells.bisect`).  So two tree cells that touch share the very
same float face and the proven cells of a block tile it without gaps: their union is the box with the block's
outer faces, which lie within a few ulps of the ideal grid points `-w + i d`.  The index range of H is taken with
a margin of `MARGIN * d` (far above those ulps and the rounding of `(x + w) / d`): `i_lo = floor((lo + w)/d -
MARGIN)`, `i_hi = floor((hi + w)/d + MARGIN)`, so `H.lo >= -w + i_lo d + MARGIN d` and `H.hi <= -w + (i_hi + 1) d
- MARGIN d` hold with room to spare, and H lies in the union of the block's proven cells.  A proven box is
registered only if its corners are grid points (to `ALIGN * d`); others are left out (fewer occupied cells: still
sound, only stricter).  Above `MAX_CELLS` finest cells (memory) the target is empty.
"""

from __future__ import annotations

import itertools

import numpy as np

MARGIN = 1e-6   # index margin, in cells
ALIGN = 1e-6    # a registered corner is within this many cells of a grid point
MAX_CELLS = 2 ** 22


class TilingTarget:
    """Union of proven window-tree cells `[lo_k, hi_k]` (`(P, n)`) on the grid of `N` cells per axis of
    `[-window, window]^n`; `inside(S, hull)` as every target (module docstring)."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, window: float, cells_per_axis: int, name: str = "tiling"):
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        self.name, self.w, self.N = name, float(window), int(cells_per_axis)
        self.n = lo.shape[1]
        self.d = 2.0 * self.w / self.N
        self.sat = None
        if lo.shape[0] == 0 or self.N ** self.n > MAX_CELLS:
            return
        a, b = (lo + self.w) / self.d, (hi + self.w) / self.d
        i0, i1 = np.rint(a).astype(np.int64), np.rint(b).astype(np.int64)
        aligned = (np.all(np.abs(a - i0) <= ALIGN, axis=1) & np.all(np.abs(b - i1) <= ALIGN, axis=1)
                   & np.all((i0 >= 0) & (i1 <= self.N) & (i1 > i0), axis=1))
        occ = np.zeros((self.N,) * self.n, np.int32)
        for k in np.flatnonzero(aligned):
            occ[tuple(slice(int(p), int(q)) for p, q in zip(i0[k], i1[k], strict=True))] = 1
        sat = np.pad(occ, [(1, 0)] * self.n)          # sat[j] = number of occupied cells with index < j
        for ax in range(self.n):
            sat = np.cumsum(sat, axis=ax, dtype=np.int64)
        self.sat = sat
        self.registered = int(aligned.sum())

    def _occupied(self, i_lo: np.ndarray, i_hi: np.ndarray) -> np.ndarray:
        """`(m,)` number of occupied cells in the blocks `[i_lo, i_hi]` (inclusive), inclusion-exclusion."""
        total = np.zeros(i_lo.shape[0], np.int64)
        for bits in itertools.product((0, 1), repeat=self.n):
            sign = (-1) ** (self.n - sum(bits))
            corner = np.where(np.array(bits, bool), i_hi + 1, i_lo)
            total += sign * self.sat[tuple(corner.T)]
        return total

    def inside(self, S, hull) -> np.ndarray:
        m = hull.lo.shape[0]
        out = np.zeros(m, bool)
        if self.sat is None or m == 0:
            return out
        with np.errstate(invalid="ignore"):
            i_lo = np.floor((hull.lo + self.w) / self.d - MARGIN)
            i_hi = np.floor((hull.hi + self.w) / self.d + MARGIN)
        ok = np.all(np.isfinite(i_lo) & np.isfinite(i_hi) & (i_lo >= 0) & (i_hi <= self.N - 1), axis=1)
        idx = np.flatnonzero(ok)
        if idx.size:
            lo_i, hi_i = i_lo[idx].astype(np.int64), i_hi[idx].astype(np.int64)
            volume = np.prod(hi_i - lo_i + 1, axis=1)
            out[idx] = self._occupied(lo_i, hi_i) == volume
        return out


def window_tiling(lo: np.ndarray, hi: np.ndarray, family: np.ndarray, settings, name: str = "tiling"):
    """The `TilingTarget` of the window-tree boxes among proven boxes (`family == WINDOW`), or None when there
    is none or the grid is too large (`MAX_CELLS`)."""
    from certroa.certificates.flow.cells import WINDOW

    sel = np.asarray(family) == WINDOW
    N = int(settings.box_grid) * 2 ** int(settings.box_depth)
    if not sel.any() or N ** lo.shape[1] > MAX_CELLS:
        return None
    return TilingTarget(lo[sel], hi[sel], settings.window, N, name=name)
