"""The Lyapunov-candidate contract the verifier checks (quadratic, neural, ...).

A candidate is a C^2 function `V : R^n -> R` with a strict minimum at the SEP (`V(0) = 0` is not required,
only that the sublevel sets around the SEP are what one wants to certify).  The verifier needs, per
axis box `[lo, hi]` (a *cell*), rigorous bounds

    v_lo <= V(x) <= v_hi,   ||grad V(x)||_2 <= grad_sup,   ||Hess V(x)||_2 <= hess_sup   for all x in the cell,

and optionally a direct rigorous upper bound of the Lie derivative `Vdot = grad V . f` over each cell
(`lie_upper`), min-combined with the Lipschitz bound of the verifier.  Point evaluations (`value`, `grad`)
are float64 and are used at cell centres only; round-off there is covered by the verifier's slack.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CellBounds:
    """Rigorous per-cell bounds, each an `(m,)` float64 array (m cells).

    Attributes:
        v_lo, v_hi: `v_lo <= V(x) <= v_hi` on the cell.
        grad_sup: `sup ||grad V(x)||_2` on the cell (upper bound).
        hess_sup: `sup ||Hess V(x)||_2` (spectral norm) on the cell (upper bound).
    """

    v_lo: np.ndarray
    v_hi: np.ndarray
    grad_sup: np.ndarray
    hess_sup: np.ndarray


class Candidate(ABC):
    """A Lyapunov candidate `V` on `R^n` (SEP-shifted coordinates).

    Subclasses set `n` and implement `value`, `grad`, `cell_bounds`; `lie_upper`, `contract` and
    `sublevel_box` are optional refinements (return None when not available).
    """

    n: int

    @abstractmethod
    def value(self, X: np.ndarray) -> np.ndarray:
        """`V` at each row of the `(m, n)` array `X`; returns `(m,)` float64."""

    @abstractmethod
    def grad(self, X: np.ndarray) -> np.ndarray:
        """`grad V` at each row of `X` `(m, n)`; returns `(m, n)` float64."""

    @abstractmethod
    def cell_bounds(self, lo: np.ndarray, hi: np.ndarray) -> CellBounds:
        """Rigorous bounds over the boxes `[lo_k, hi_k]` (`lo`, `hi` each `(m, n)`, `lo <= hi`)."""

    def identity(self) -> dict | None:
        """`{"type", "digest", ...}`: what identifies V exactly (a verdict records it, and a region made from the
        verdict must be a sublevel set of the same V: `Region.sublevel_set`); None when V has no stored form."""
        return None

    def value_bounds(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`(m,)` rigorous `(v_lo, v_hi)` over each box; override when cheaper than `cell_bounds`."""
        cb = self.cell_bounds(lo, hi)
        return cb.v_lo, cb.v_hi

    def lie_upper(self, system, lo: np.ndarray, hi: np.ndarray, level: float | None = None,
                  exclude=None) -> np.ndarray | None:
        """Optional `(m,)` rigorous upper bounds of `sup grad V . f` over each box, or None.

        With `level` and/or `exclude` (a verified QuadraticSublevel/Ball) the bound may be of the supremum over
        only the part of the box inside `{V <= level}` and outside `exclude` (all the verifier has to prove);
        a candidate may ignore them."""
        return None

    def bounds_and_lie(self, system, lo: np.ndarray, hi: np.ndarray, level: float | None = None, exclude=None,
                       lie: bool = True) -> tuple[CellBounds, np.ndarray | None]:
        """`cell_bounds(lo, hi)` and (if `lie`) `lie_upper(system, lo, hi, level, exclude)`; override to share work."""
        return self.cell_bounds(lo, hi), (self.lie_upper(system, lo, hi, level, exclude) if lie else None)

    def contract(self, lo: np.ndarray, hi: np.ndarray, c: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Optional rigorous contraction: boxes `(lo', hi')` (each `(m, n)`, inside `[lo, hi]`) that still
        contain `[lo, hi] ∩ {V <= c}`; a row with some `lo' > hi'` means the intersection is empty.  None when
        not available (the verifier then tests the whole cell)."""
        return None

    def sublevel_box(self, c: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Optional box `(lo, hi)` (each `(n,)`) proven to contain the whole set `{V <= c}`, or None.

        When None, the verifier needs an explicit `domain` and proves `V > c` on the domain's boundary.
        """
        return None

    def lie(self, system, X: np.ndarray) -> np.ndarray:
        """Float64 Lie derivative `grad V(x) . f(x)` at each row of `X`; `(m,)`."""
        X = np.asarray(X, dtype=np.float64)
        return np.einsum("mi,mi->m", self.grad(X), system.f(X))
