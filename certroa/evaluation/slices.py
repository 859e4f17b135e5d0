"""2-D slice windows of a system's evaluation settings (paper Section IV; docs/model.md section 6).

A slice `(i, j)` is the plane through the SEP spanned by coordinates i and j, with every other
coordinate fixed at 0, cut to the square window `[-w, w]^2`.  Points of a slice are embedded in R^n
so that any Region answers `contains` on them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certroa.errors import ConfigError


@dataclass(frozen=True)
class Slice:
    """The slice through the SEP spanned by coordinates `pair = (i, j)` (0-based) of R^n.

    Attributes:
        pair: the two free coordinates, `i != j`, both in `range(n)`.
        n: dimension of the state space.
        window: half-width w of the square window `[-w, w]^2`.
    """

    pair: tuple[int, int]
    n: int
    window: float

    def __post_init__(self):
        i, j = self.pair
        if not (0 <= i < self.n and 0 <= j < self.n and i != j):
            raise ConfigError(f"slice {self.pair} needs two different coordinates in 0..{self.n - 1}")
        if not self.window > 0:
            raise ConfigError(f"slice window half-width must be positive, got {self.window}")

    @property
    def name(self) -> str:
        """Name used in results files and tables, e.g. `"x1,x3"` (1-based)."""
        return f"x{self.pair[0] + 1},x{self.pair[1] + 1}"

    @property
    def area(self) -> float:
        """Area `(2w)^2` of the window."""
        return (2.0 * self.window) ** 2

    def embed(self, U: np.ndarray) -> np.ndarray:
        """`(m, 2)` slice coordinates -> `(m, n)` states with the other coordinates at 0."""
        U = np.asarray(U, dtype=np.float64)
        if U.ndim != 2 or U.shape[1] != 2:
            raise ConfigError(f"slice coordinates must be an (m, 2) array, got shape {U.shape}")
        X = np.zeros((U.shape[0], self.n))
        X[:, self.pair[0]] = U[:, 0]
        X[:, self.pair[1]] = U[:, 1]
        return X

    def uniform(self, samples: int, seed: int) -> np.ndarray:
        """`(samples, n)` states uniform on the window (slice plane), from `numpy.random.default_rng(seed)`."""
        rng = np.random.default_rng(seed)
        return self.embed(rng.uniform(-self.window, self.window, size=(int(samples), 2)))

    def axis(self, k: int) -> np.ndarray:
        """`(k,)` cell-centre coordinates of a k x k grid of equal cells on `[-w, w]`."""
        h = 2.0 * self.window / k
        return -self.window + h * (np.arange(k) + 0.5)

    def grid(self, axis: np.ndarray) -> np.ndarray:
        """`(k*k, n)` states of the grid `axis x axis`, row `a*k + b` = (axis[a], axis[b]).

        This is the oracle's truth-map convention: `labels[a, b]` belongs to first coordinate
        `axis[a]` and second coordinate `axis[b]` (`numpy.meshgrid(..., indexing="ij")`).
        """
        A, B = np.meshgrid(axis, axis, indexing="ij")
        return self.embed(np.column_stack([A.ravel(), B.ravel()]))


def slices_of(system, window: float | None = None) -> list[Slice]:
    """The slices of `system.evaluation` (pairs and window; `window` overrides the half-width)."""
    ev = system.evaluation
    w = float(ev.window if window is None else window)
    return [Slice(tuple(p), system.n, w) for p in ev.slices]


def slice_by_name(system, name: str, window: float | None = None) -> Slice:
    """The slice named like `"x1,x3"` of `system` (need not be listed in the case file)."""
    try:
        i, j = (int(t.strip().lstrip("x")) - 1 for t in name.split(","))
    except ValueError:
        raise ConfigError(f"slice {name!r} is not of the form \"x1,x3\"") from None
    w = float(system.evaluation.window if window is None else window)
    return Slice((i, j), system.n, w)
