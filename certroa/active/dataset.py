"""`LabelledData`: the GP's training set, kept bounded.

Sources: 0 core samples, 1 far-field pseudo-negatives, 2 oracle queries, 3 inherited trajectory points.

Thinning of inherited points (eq. inherit), in this order:
1. the oracle already returns `N_traj` points per stable trajectory (equally spaced in time);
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
    """Growing `(X (M, n), y (M,), source (M,))`."""

    def __init__(self, X: np.ndarray, y: np.ndarray, source: np.ndarray):
        self.X = np.asarray(X, np.float64)
        self.y = np.asarray(y, np.float64)
        self.source = np.asarray(source, np.int8)

    def __len__(self) -> int:
        return len(self.y)

    def add(self, X: np.ndarray, y: np.ndarray, source: int) -> None:
        X = np.asarray(X, np.float64).reshape(-1, self.X.shape[1])
        self.X = np.vstack([self.X, X])
        self.y = np.concatenate([self.y, np.asarray(y, np.float64)])
        self.source = np.concatenate([self.source, np.full(len(X), source, np.int8)])

    def add_inherited(self, X: np.ndarray, thin_radius: float) -> int:
        """Add positives from stable trajectories after thinning step 2; returns how many were kept."""
        X = np.asarray(X, np.float64).reshape(-1, self.X.shape[1])
        if len(X) == 0:
            return 0
        if thin_radius > 0:
            d, _ = cKDTree(self.X).query(X)
            X = X[d >= thin_radius]
            kept: list[int] = []
            for i in range(len(X)):
                if not kept or np.min(np.linalg.norm(X[kept] - X[i], axis=1)) >= thin_radius:
                    kept.append(i)
            X = X[kept]
        self.add(X, np.ones(len(X)), INHERITED)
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
            self.X, self.y, self.source = self.X[mask], self.y[mask], self.source[mask]
            dropped += len(drop)
        return dropped
