"""`BoxIndex`: which of many axis boxes contains a query box or point (uniform-grid hashes, exact tests).

The boxes are grouped into size classes (`floor(log2)` of a box's largest edge).  Each class has its own uniform
grid, with cells along each axis d of size `s_d >= max_k (hi_k - lo_k)_d` over the class (every box then meets
at most two or three cells per axis), and each box is registered in every cell it meets.  A box containing a query
contains the query's centre, so in each class only the boxes registered in the centre's cell are tested, with
exact float comparisons (`lo <= q_lo` and `q_hi <= hi`); and a query with an edge longer than every box of a class
(`fl(q_hi - q_lo) > max fl(hi - lo)`: rounding is monotone, so a containing box is never missed) skips the class.
The answer is the lowest index over the classes.  Why classes: the proven boxes of a quadtree range over many
sizes; one grid sized by the largest box would put thousands of small boxes in each cell, and every query would be
compared with all of them.  All work is vectorised over queries and candidates.
"""

from __future__ import annotations

import numpy as np

#: candidate pairs (query, box) tested at once: bounds the memory of a lookup
PAIRS = 1 << 20


class _Grid:
    """One size class: the boxes `ids` (ascending global indices) on one uniform grid (module docstring)."""

    def __init__(self, ids: np.ndarray, lo: np.ndarray, hi: np.ndarray):
        self.ids, self.lo, self.hi = ids, lo[ids], hi[ids]
        n = lo.shape[1]
        edge = self.hi - self.lo
        self.max_edge = edge.max(0)
        self.origin = self.lo.min(0)
        span = self.hi.max(0) - self.origin
        # at most 2^min(40, 60/n) cells per axis: cell numbers are exact in float64 and a cell's linear number
        # fits in int64 (any cell size > 0 is correct: a box is registered in every cell it meets; the size only
        # sets how many boxes share a cell)
        cap = float(2 ** min(40, 60 // n))
        self.size = np.maximum(np.maximum(self.max_edge, span / cap), 1e-300)
        first, last = self._cell(self.lo), self._cell(self.hi)
        self.dims = (last.max(0) + 1).astype(np.int64)
        counts = last - first + 1                                             # (P, n) cells met per axis
        per = np.prod(counts, axis=1)
        box = np.repeat(np.arange(ids.size), per)
        rank = np.arange(box.size) - np.repeat(np.cumsum(per) - per, per)     # which of its cells, 0..per-1
        keys = np.empty((box.size, n), np.int64)
        for d in range(n - 1, -1, -1):                                        # mixed-radix digits of rank
            c = counts[box, d]
            keys[:, d] = first[box, d] + rank % c
            rank = rank // c
        lin = self._linear(keys)
        order = np.lexsort((box, lin))                                        # by cell, boxes ascending within
        lin, self.members = lin[order], box[order]
        self.cells, start = np.unique(lin, return_index=True)
        self.start = np.append(start, lin.size).astype(np.int64)

    def _cell(self, X: np.ndarray) -> np.ndarray:
        return np.floor((X - self.origin) / self.size).astype(np.int64)

    def _linear(self, keys: np.ndarray) -> np.ndarray:
        out = np.zeros(keys.shape[0], np.int64)
        for d in range(keys.shape[1]):
            out = out * self.dims[d] + keys[:, d]
        return out

    def find(self, qlo: np.ndarray, qhi: np.ndarray, out: np.ndarray) -> None:
        """Lower `out` `(m,)` (global indices, `np.iinfo(int64).max` for none) to the lowest box of this class
        containing each query."""
        with np.errstate(invalid="ignore", over="ignore"):
            fits = np.all(qhi - qlo <= self.max_edge, axis=1)                 # False for non-finite queries too
            centre = 0.5 * (qlo + qhi)
            keys = np.floor((centre - self.origin) / self.size)
        fits &= np.all(np.isfinite(keys) & (keys >= 0) & (keys < self.dims), axis=1)
        q = np.flatnonzero(fits)
        if q.size == 0:
            return
        lin = self._linear(keys[q].astype(np.int64))
        pos = np.searchsorted(self.cells, lin)
        hit = pos < self.cells.size
        hit[hit] = self.cells[pos[hit]] == lin[hit]
        q, pos = q[hit], pos[hit]
        a, b = self.start[pos], self.start[pos + 1]
        cum = np.cumsum(b - a)
        k0 = 0
        while k0 < q.size:                                                    # chunks of at most PAIRS pairs
            base = cum[k0 - 1] if k0 else 0
            k1 = max(k0 + 1, int(np.searchsorted(cum, base + PAIRS, side="right")))
            qq, aa, nn = q[k0:k1], a[k0:k1], (b - a)[k0:k1]
            rq = np.repeat(qq, nn)
            rc = self.members[np.repeat(aa, nn) + np.arange(rq.size) - np.repeat(np.cumsum(nn) - nn, nn)]
            inside = np.all((self.lo[rc] <= qlo[rq]) & (qhi[rq] <= self.hi[rc]), axis=1)
            np.minimum.at(out, rq[inside], self.ids[rc[inside]])
            k0 = k1


class BoxIndex:
    """Index of the boxes `[lo_k, hi_k]` (`(P, n)` each)."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray):
        self.lo, self.hi = np.asarray(lo, float).reshape(-1, np.shape(lo)[-1]), np.asarray(hi, float)
        self.hi = self.hi.reshape(self.lo.shape)
        self.n = self.lo.shape[1]
        self.grids: list[_Grid] = []
        if self.lo.shape[0] == 0:
            return
        edge = np.max(self.hi - self.lo, axis=1)
        level = np.frexp(np.maximum(edge, 1e-300))[1]                         # floor(log2(edge)) + 1
        for lv in np.unique(level):
            self.grids.append(_Grid(np.flatnonzero(level == lv), self.lo, self.hi))

    def __len__(self) -> int:
        return self.lo.shape[0]

    def find(self, qlo: np.ndarray, qhi: np.ndarray) -> np.ndarray:
        """`(m,)` index of the first registered box (lowest index) containing each query box, -1 if none."""
        qlo, qhi = np.asarray(qlo, float), np.asarray(qhi, float)
        none = np.iinfo(np.int64).max
        out = np.full(qlo.shape[0], none, dtype=np.int64)
        for g in self.grids:
            g.find(qlo, qhi, out)
        out[out == none] = -1
        return out

    def contains_points(self, X: np.ndarray) -> np.ndarray:
        """`(m,)` bool: the point lies in some registered box."""
        X = np.asarray(X, float)
        return self.find(X, X) >= 0
