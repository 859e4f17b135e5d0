"""`BoxIndex`: which of many axis boxes contains a query box or point (uniform-grid hash, exact tests).

The grid has, along each axis d, cells of size `s_d = max_k (hi_k - lo_k)_d` (every box then meets at most two
cells per axis).  A box containing a query contains the query's centre, so only the boxes registered in the
centre's cell are tested, with exact float comparisons (`lo <= q_lo` and `q_hi <= hi`).  Queries are grouped by
cell, so the cost is one vectorised test per occupied cell.
"""

from __future__ import annotations

import itertools

import numpy as np


class BoxIndex:
    """Index of the boxes `[lo_k, hi_k]` (`(P, n)` each)."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray):
        self.lo, self.hi = np.asarray(lo, float).reshape(-1, np.shape(lo)[-1]), np.asarray(hi, float)
        self.hi = self.hi.reshape(self.lo.shape)
        self.n = self.lo.shape[1]
        self.cells: dict[tuple, np.ndarray] = {}
        if self.lo.shape[0] == 0:
            return
        self.origin = self.lo.min(0)
        self.size = np.maximum((self.hi - self.lo).max(0), 1e-12)
        first = self._cell(self.lo)
        last = self._cell(self.hi)
        buckets: dict[tuple, list[int]] = {}
        for k in range(self.lo.shape[0]):
            ranges = [range(int(a), int(b) + 1) for a, b in zip(first[k], last[k], strict=True)]
            for key in itertools.product(*ranges):
                buckets.setdefault(key, []).append(k)
        self.cells = {key: np.asarray(v, dtype=np.int64) for key, v in buckets.items()}

    def __len__(self) -> int:
        return self.lo.shape[0]

    def _cell(self, X: np.ndarray) -> np.ndarray:
        return np.floor((X - self.origin) / self.size).astype(np.int64)

    def find(self, qlo: np.ndarray, qhi: np.ndarray) -> np.ndarray:
        """`(m,)` index of the first registered box (lowest index) containing each query box, -1 if none."""
        qlo, qhi = np.asarray(qlo, float), np.asarray(qhi, float)
        out = np.full(qlo.shape[0], -1, dtype=np.int64)
        if not self.cells or qlo.shape[0] == 0:
            return out
        centre = 0.5 * (qlo + qhi)
        finite = np.all(np.isfinite(centre), axis=1)
        keys = self._cell(np.where(finite[:, None], centre, 0.0))
        uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        order = np.argsort(inverse, kind="stable")
        bounds = np.searchsorted(inverse[order], np.arange(uniq.shape[0] + 1))
        for u in range(uniq.shape[0]):
            cand = self.cells.get(tuple(uniq[u].tolist()))
            if cand is None:
                continue
            q = order[bounds[u]:bounds[u + 1]]
            q = q[finite[q]]
            inside = np.all((self.lo[cand][None] <= qlo[q][:, None]) & (qhi[q][:, None] <= self.hi[cand][None]),
                            axis=2)                                  # (queries, candidates)
            hit = inside.any(axis=1)
            out[q[hit]] = cand[np.argmax(inside[hit], axis=1)]
        return out

    def contains_points(self, X: np.ndarray) -> np.ndarray:
        """`(m,)` bool: the point lies in some registered box."""
        X = np.asarray(X, float)
        return self.find(X, X) >= 0
