"""Ground-truth maps: oracle labels on a 2-D slice grid of the evaluation window, or on uniform box samples.

A slice `(a, b)` fixes every other coordinate at 0 (the SEP, docs/model.md section 6).  The window half-width `w` is the
case file's `[evaluation] window` (default 0.8, the paper's Case II window, used for Case III too).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certroa.errors import ConfigError
from certroa.oracle.result import OracleResult


@dataclass
class TruthMap:
    """Labels of a slice grid: `labels[i, j]` is the state with coordinate a = `axis[i]`, b = `axis[j]`."""

    labels: np.ndarray  # (grid, grid) int8
    axis: np.ndarray  # (grid,)
    pair: tuple[int, int]
    window: float
    result: OracleResult


def _window(system, window: float | None) -> float:
    w = float(system.evaluation.window if window is None else window)
    if not w > 0:
        raise ConfigError(f"window must be positive, got {w}")
    return w


def slice_grid(system, pair: tuple[int, int], grid: int, window: float | None = None):
    """`(axis (grid,), X (grid*grid, n))`; row `i * grid + j` of X has x_a = axis[i], x_b = axis[j]."""
    a, b = pair
    if not (0 <= a < system.n and 0 <= b < system.n and a != b):
        raise ConfigError(f"slice {pair} needs two different coordinates among 0..{system.n - 1}")
    if not isinstance(grid, (int, np.integer)) or grid < 2:
        raise ConfigError(f"grid must be an integer >= 2, got {grid!r}")
    w = _window(system, window)
    axis = np.linspace(-w, w, int(grid))
    A, B = np.meshgrid(axis, axis, indexing="ij")
    X = np.zeros((grid * grid, system.n))
    X[:, a], X[:, b] = A.ravel(), B.ravel()
    return axis, X


def box_samples(system, count: int, window: float | None = None, seed: int = 0) -> np.ndarray:
    """`(count, n)` uniform samples of the hypercube `[-w, w]^n` (seeded)."""
    if not isinstance(count, (int, np.integer)) or count < 1:
        raise ConfigError(f"the number of box samples must be a positive integer, got {count!r}")
    w = _window(system, window)
    return np.random.default_rng(seed).uniform(-w, w, size=(int(count), system.n))


def truth_slice(oracle, system, pair, grid: int = 201, window: float | None = None, safe_region=None,
                progress: bool = False) -> TruthMap:
    """Oracle labels of the slice grid (`slice_grid`)."""
    axis, X = slice_grid(system, pair, grid, window)
    res = oracle.label(X, safe_region=safe_region, progress=progress)
    return TruthMap(res.labels.reshape(grid, grid), axis, tuple(pair), _window(system, window), res)


def truth_box(oracle, system, count: int, window: float | None = None, seed: int = 0, safe_region=None,
              progress: bool = False) -> tuple[np.ndarray, OracleResult]:
    """`(X, result)` for `count` uniform samples of the window hypercube."""
    X = box_samples(system, count, window, seed)
    return X, oracle.label(X, safe_region=safe_region, progress=progress)
