"""The paper's ROA size: percentage of an evaluation window covered by a region.

Three estimators of `100 * |R ∩ W| / |W|`:

* `mc_slice` — Monte-Carlo on the 2-D slice window with the paper's sample counts (Section IV:
  2e5 samples for Case I, 1e5 per slice otherwise), seeded; standard error
  `100 * sqrt(p (1 - p) / N)`.
* `grid_slice` — a deterministic k x k grid of equal cells.  The estimate counts cell centres; the
  error bar comes from the cells whose centre and four corners do not all agree (boundary cells):
  `lo` counts only cells fully agreed inside, `hi` adds every boundary cell.  The bracket is exact
  for any region whose boundary crossing a cell shows at a corner or the centre (true of ellipses,
  and of any region whose features are wider than a cell); a feature thinner than a cell can escape it.
* `mc_box` — Monte-Carlo on the whole hypercube `[-w, w]^n` (not only slices).

All functions take any Region (`contains` on `(m, n)` arrays) and evaluate it in batches so that
memory stays bounded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certroa.errors import ConfigError
from certroa.evaluation.slices import Slice

#: rows per `contains` call: bounds memory for big regions.  The LCB readout's segment certification holds
#: per-row pieces of every bisection depth: its peak grows with the rows of a call (Case I readout, measured:
#: about +200 MB at 8,000 rows and +450 MB at 20,000; the old 50,000 gave a 1.7 GB process peak), while its CPU time
#: per row is flat from a few thousand rows on.  Membership is per row, so the batch never changes an answer.
BATCH = 10_000


@dataclass(frozen=True)
class AreaEstimate:
    """A covered percentage with its uncertainty.

    Attributes:
        pct: estimate of `100 |R ∩ W| / |W|`.
        stderr: Monte-Carlo standard error in percentage points (0 for the grid estimator).
        lo, hi: bracket in percent (grid estimator; `pct -/+ 3 stderr` clipped to [0, 100] for Monte Carlo).
        samples: number of points evaluated.
        method: `"montecarlo"` or `"grid"`.
    """

    pct: float
    stderr: float
    lo: float
    hi: float
    samples: int
    method: str

    def to_dict(self) -> dict:
        return {"pct": self.pct, "stderr": self.stderr, "lo": self.lo, "hi": self.hi,
                "samples": self.samples, "method": self.method}


def contains_batched(region, X: np.ndarray, batch: int = BATCH) -> np.ndarray:
    """`region.contains` on an `(m, n)` array in batches of `batch` rows; returns `(m,)` bool."""
    X = np.asarray(X, dtype=np.float64)
    out = np.empty(X.shape[0], dtype=bool)
    for s in range(0, X.shape[0], batch):
        out[s:s + batch] = region.contains(X[s:s + batch])
    return out


def _mc(inside: np.ndarray) -> AreaEstimate:
    N = inside.size
    p = float(np.mean(inside))
    se = 100.0 * float(np.sqrt(p * (1 - p) / N))
    return AreaEstimate(100 * p, se, max(0.0, 100 * p - 3 * se), min(100.0, 100 * p + 3 * se), N, "montecarlo")


def _check_samples(samples: int) -> int:
    if int(samples) < 1:
        raise ConfigError(f"Monte-Carlo samples must be >= 1, got {samples}")
    return int(samples)


def mc_slice(region, sl: Slice, samples: int, seed: int) -> AreaEstimate:
    """Monte-Carlo percentage of the slice window `sl` inside `region` (`samples` uniform points, `seed`)."""
    return _mc(contains_batched(region, sl.uniform(_check_samples(samples), seed)))


def mc_box(region, n: int, window: float, samples: int, seed: int) -> AreaEstimate:
    """Monte-Carlo percentage of the hypercube `[-window, window]^n` inside `region`."""
    X = box_samples(n, window, _check_samples(samples), seed)
    return _mc(contains_batched(region, X))


def box_samples(n: int, window: float, samples: int, seed: int) -> np.ndarray:
    """`(samples, n)` uniform states of `[-window, window]^n` from `numpy.random.default_rng(seed)`."""
    return np.random.default_rng(seed).uniform(-window, window, size=(int(samples), int(n)))


def grid_slice(region, sl: Slice, k: int) -> AreaEstimate:
    """Deterministic k x k cell estimate of the covered percentage of the slice window, with bracket.

    Evaluates the `k^2` cell centres and the `(k+1)^2` cell corners: `pct` = share of centres inside;
    `lo` = share of cells whose centre and four corners are all inside; `hi` = `100 - ` share of cells
    all outside.
    """
    if int(k) < 2:
        raise ConfigError(f"grid resolution k must be >= 2, got {k}")
    k = int(k)
    centres = contains_batched(region, sl.grid(sl.axis(k))).reshape(k, k)
    corners = contains_batched(region, sl.grid(np.linspace(-sl.window, sl.window, k + 1))).reshape(k + 1, k + 1)
    stack = np.stack([centres, corners[:-1, :-1], corners[1:, :-1], corners[:-1, 1:], corners[1:, 1:]])
    all_in, all_out = stack.all(axis=0), (~stack).all(axis=0)
    pct = 100.0 * float(centres.mean())
    return AreaEstimate(pct, 0.0, 100.0 * float(all_in.mean()), 100.0 - 100.0 * float(all_out.mean()), k * k, "grid")
