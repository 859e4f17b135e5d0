"""`LabelledData`: the GP's training set, kept bounded.

Sources: 0 core samples, 1 far-field pseudo-negatives, 2 oracle queries, 3 inherited trajectory points.

The sparse surrogate uses every point.  For the exact surrogate (paper preset) inherited points are thinned, in
this order:
1. the oracle already returns `N_traj` points per trajectory (evenly spaced in arc length);
2. an inherited point closer than `thin_radius` to any point already in the data (or to one accepted
   before it in the same batch) is dropped: next to a kept point it adds almost no information, and
   near-duplicates make `K + alpha I` ill-conditioned;
3. if the set still exceeds `max_points`, the inherited point with the smallest nearest-neighbour distance
   is dropped repeatedly (densest first) until it fits.  Core samples, pseudo-labels and queries are never
   dropped.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

CORE, FAR, QUERY, INHERITED = 0, 1, 2, 3


class LabelledData:
    """Growing `(X (M, n), y (M,), source (M,), t (M,))`: states, 0/1 labels, where each came from, and the time
    the oracle still needed to decide it (`t_decide` of its trajectory minus its time on it; 0 for core samples and
    pseudo-labels, NaN when unknown): what the `entry_time` target of `certroa.active.targets` is made of."""

    def __init__(self, X: np.ndarray, y: np.ndarray, source: np.ndarray, t: np.ndarray | None = None):
        self.X = np.asarray(X, np.float64)
        self.y = np.asarray(y, np.float64)
        self.source = np.asarray(source, np.int8)
        self.t = np.zeros(len(self.y)) if t is None else np.asarray(t, np.float64)

    def __len__(self) -> int:
        return len(self.y)

    def add(self, X: np.ndarray, y: np.ndarray, source: int, t: np.ndarray | None = None) -> None:
        X = np.asarray(X, np.float64).reshape(-1, self.X.shape[1])
        self.X = np.vstack([self.X, X])
        self.y = np.concatenate([self.y, np.asarray(y, np.float64)])
        self.source = np.concatenate([self.source, np.full(len(X), source, np.int8)])
        self.t = np.concatenate([self.t, np.zeros(len(X)) if t is None else np.asarray(t, np.float64)])

    def add_inherited(self, X: np.ndarray, thin_radius: float, y: np.ndarray | None = None,
                      t: np.ndarray | None = None) -> int:
        """Add inherited points (labels `y`, default all stable) after thinning step 2; returns how many were kept."""
        X = np.asarray(X, np.float64).reshape(-1, self.X.shape[1])
        y = np.ones(len(X)) if y is None else np.asarray(y, np.float64)
        t = np.zeros(len(X)) if t is None else np.asarray(t, np.float64)
        if len(X) == 0:
            return 0
        if thin_radius > 0:
            d, _ = cKDTree(self.X).query(X)
            far = d >= thin_radius
            X, y, t = X[far], y[far], t[far]
            kept: list[int] = []
            for i in range(len(X)):
                if not kept or np.min(np.linalg.norm(X[kept] - X[i], axis=1)) >= thin_radius:
                    kept.append(i)
            X, y, t = X[kept], y[kept], t[kept]
        self.add(X, y, INHERITED, t)
        return len(X)

    def cap(self, max_points: int) -> int:
        """Thinning step 3; returns how many inherited points were dropped."""
        dropped = 0
        while len(self) > max_points:
            inh = np.flatnonzero(self.source == INHERITED)
            if inh.size == 0:
                break
            d, _ = cKDTree(self.X).query(self.X[inh], k=2)
            excess = min(len(self) - max_points, max(1, inh.size // 10))
            drop = inh[np.argsort(d[:, 1], kind="stable")[:excess]]
            mask = np.ones(len(self), dtype=bool)
            mask[drop] = False
            self.X, self.y, self.source, self.t = self.X[mask], self.y[mask], self.source[mask], self.t[mask]
            dropped += len(drop)
        return dropped
