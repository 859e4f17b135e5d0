"""Memberships computed once per region and point set, reused by every stage of a run.

    cache = MaskCache()
    region = cache.wrap(load_region("runs/case1/regions/proposed.npz"))
    mc_slice(region, sl, 200_000, seed)      # evaluates `contains` on the samples
    compare_box(region, X, labels)            # ... and on the box samples
    proven_share(region, flow, ...)           # the same slice samples again: answered from the cache

Why: a run asks the same region about the same states several times (the Monte-Carlo slice samples by the ROA
size and by the flow share; the figure raster by the comparison figure and by the GP figure), and some rules are
costly per state (the LCB readout certifies a segment per state, about 1-2 ms each).  `contains` is a pure function
of the states (a Region is fixed once built), so a mask computed once answers every later call on the same array.

The key of a call is the exact content of the `(m, n)` float64 array (its shape and a BLAKE2b digest of its
bytes), never its identity or a name: two calls share a mask only when they ask about bit-identical states, so a
cached answer is the answer `contains` gives.  Calls with fewer than `min_rows` rows (the bisection along a ray in
the figures, one state per call) go straight to the region: hashing them costs more than it saves.  The cache holds
only `(m,)` bool masks (1 byte per state).  Not thread-safe (a run evaluates in one thread).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

#: calls with fewer rows than this are not cached (single states of a bisection)
MIN_ROWS = 64


@dataclass
class CacheStats:
    """Rows of `contains` work per wrapped region: `evaluated` by the region, `served` from a stored mask."""

    calls: int = 0
    hits: int = 0
    evaluated: int = 0
    served: int = 0

    def to_dict(self) -> dict:
        return {"calls": self.calls, "hits": self.hits, "rows_evaluated": self.evaluated, "rows_served": self.served}


def digest(X: np.ndarray) -> tuple:
    """The key of a point set: `(shape, BLAKE2b-128 of the C-ordered float64 bytes)`."""
    X = np.ascontiguousarray(X, dtype=np.float64)
    return X.shape, hashlib.blake2b(X.view(np.uint8), digest_size=16).digest()


class CachedRegion:
    """A Region whose `contains` answers from `cache` when it has seen the same states; every other attribute
    (`n`, `name`, `kind`, `status`, `bounding_box`, a readout's `posterior`, ...) is the wrapped region's."""

    def __init__(self, region, cache: "MaskCache"):
        self.region, self._cache = region, cache
        self.stats = CacheStats()
        self._masks: dict[tuple, np.ndarray] = {}

    def __getattr__(self, name):  # called only for attributes this proxy does not have
        return getattr(self.__dict__["region"], name)

    def contains(self, X) -> np.ndarray:
        """`(m,)` bool, as `region.contains(X)`."""
        X = np.asarray(X, dtype=np.float64)
        self.stats.calls += 1
        if not self._cache.enabled or X.ndim != 2 or X.shape[0] < self._cache.min_rows:
            self.stats.evaluated += X.shape[0] if X.ndim == 2 else 1
            return self.region.contains(X)
        key = digest(X)
        mask = self._masks.get(key)
        if mask is None:
            mask = np.asarray(self.region.contains(X), dtype=bool)
            mask.setflags(write=False)  # shared by every caller: nobody may change it
            self._masks[key] = mask
            self.stats.evaluated += X.shape[0]
        else:
            self.stats.hits += 1
            self.stats.served += X.shape[0]
        return mask.copy()

    def __repr__(self) -> str:
        return f"CachedRegion({self.region!r})"


class MaskCache:
    """One run's memberships (module docstring).  `enabled=False` evaluates every call (the reference).

    Args:
        enabled: look up and store masks.  min_rows: calls with fewer rows bypass the cache.
    """

    def __init__(self, enabled: bool = True, min_rows: int = MIN_ROWS):
        self.enabled, self.min_rows = bool(enabled), int(min_rows)
        self._wrapped: dict[int, CachedRegion] = {}

    def wrap(self, region) -> CachedRegion:
        """The cached view of `region` (the same view for the same object; a view is returned as it is)."""
        if isinstance(region, CachedRegion):
            return region
        view = self._wrapped.get(id(region))
        if view is None or view.region is not region:
            view = self._wrapped[id(region)] = CachedRegion(region, self)
        return view
