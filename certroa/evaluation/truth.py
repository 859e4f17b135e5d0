"""Ground truth: oracle labels on a slice grid or on box samples, and a region compared against them.

The paper never compares against the true ROA; certroa does.  For a region R and the oracle's
stable set T, sampled on points `x_k` with equal weights (a slice grid or uniform box samples):

    truth_pct           = 100 * mean(T)                   size of the true ROA in % of the window
    claimed_pct         = 100 * mean(R)                   the region's size on the same points

(means weighted by area: trapezoid weights on the oracle's edge-to-edge slice grids, equal on box samples)
    coverage_pct        = 100 * |R ∩ T| / |T|             share of the true ROA the region covers
    false_inclusion_pct = 100 * |R \\ T| / |window|       area claimed that is really unstable, % of window

A `verified` region must have `false_inclusion = 0` (up to oracle labelling error at the boundary).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from certroa.errors import ConfigError
from certroa.evaluation.montecarlo import contains_batched
from certroa.evaluation.slices import Slice


@dataclass
class TruthMap:
    """Oracle labels of a slice grid: `labels[a, b]` is the label of `(axis[a], axis[b])` (1 stable).

    Attributes:
        slice: the slice the grid lies in.
        axis: `(k,)` grid coordinates (both axes).
        labels: `(k, k)` int8, 1 stable, 0 unstable.
        settings: the oracle settings that produced the labels (JSON-able).
    """

    slice: Slice
    axis: np.ndarray
    labels: np.ndarray
    settings: dict = field(default_factory=dict)

    def __post_init__(self):
        self.axis = np.asarray(self.axis, dtype=np.float64)
        self.labels = np.asarray(self.labels, dtype=np.int8)
        k = self.axis.size
        if self.labels.shape != (k, k):
            raise ConfigError(f"truth map labels must be ({k}, {k}) for an axis of {k} values, got {self.labels.shape}")

    @property
    def points(self) -> np.ndarray:
        """`(k*k, n)` states of the grid, in the order of `labels.ravel()`."""
        return self.slice.grid(self.axis)

    @property
    def weights(self) -> np.ndarray:
        """`(k*k,)` area weights summing to 1: trapezoid weights (half at the window edges) when the axis runs
        edge to edge (`linspace(-w, w, k)`, the oracle's maps), else equal weights (cell-centred grids).
        Equal weights on an edge-to-edge grid would shrink every area by `((k - 1) / k)^2`."""
        w1 = np.ones(self.axis.size)
        if np.isclose(self.axis[0], -self.slice.window) and np.isclose(self.axis[-1], self.slice.window):
            w1[0] = w1[-1] = 0.5
        W = np.outer(w1, w1).ravel()
        return W / W.sum()

    @property
    def truth_pct(self) -> float:
        return 100.0 * float(np.sum(self.weights * (self.labels.ravel() == 1)))

    @classmethod
    def from_npz(cls, path: str | Path, sl: Slice) -> "TruthMap":
        """Read a map written by `certroa truth CASE --slice ... --out map.npz` (keys `labels`, `axis`)."""
        with np.load(path, allow_pickle=False) as z:
            settings = {}
            if "settings" in z.files:
                import json
                try:
                    settings = json.loads(str(z["settings"]))
                except ValueError:
                    settings = {}
            return cls(sl, z["axis"], z["labels"], settings)


@dataclass(frozen=True)
class TruthComparison:
    """One region against the oracle on one set of points (see the module docstring for the formulas)."""

    truth_pct: float
    claimed_pct: float
    coverage_pct: float
    false_inclusion_pct: float
    n_points: int
    n_false: int

    def to_dict(self) -> dict:
        return {"truth_pct": self.truth_pct, "claimed_pct": self.claimed_pct, "coverage_pct": self.coverage_pct,
                "false_inclusion_pct": self.false_inclusion_pct, "n_points": self.n_points, "n_false": self.n_false}


def compare_labels(claimed: np.ndarray, labels: np.ndarray, weights: np.ndarray | None = None) -> TruthComparison:
    """Compare `(m,)` bool claims with `(m,)` oracle labels (1 stable); `weights` `(m,)` are area weights
    (default equal)."""
    claimed = np.asarray(claimed, dtype=bool).ravel()
    stable = np.asarray(labels).ravel() == 1
    if claimed.shape != stable.shape:
        raise ConfigError(f"claims {claimed.shape} and labels {stable.shape} must have the same length")
    m = claimed.size
    w = np.full(m, 1.0 / m) if weights is None else np.asarray(weights, float) / np.sum(weights)
    t = float(np.sum(w * stable))
    coverage = 100.0 * float(np.sum(w * (claimed & stable))) / t if t > 0 else float("nan")
    return TruthComparison(100.0 * t, 100.0 * float(np.sum(w * claimed)), coverage,
                           100.0 * float(np.sum(w * (claimed & ~stable))), m, int(np.sum(claimed & ~stable)))


def compare_slice(region, truth: TruthMap) -> TruthComparison:
    """Region `region` against the truth map of one slice."""
    return compare_labels(contains_batched(region, truth.points), truth.labels.ravel(), truth.weights)


def compare_box(region, X: np.ndarray, labels: np.ndarray) -> TruthComparison:
    """Region against oracle labels of `(m, n)` box samples `X`."""
    return compare_labels(contains_batched(region, X), labels)
