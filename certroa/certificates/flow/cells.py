"""Cells to prove: slice-plane trees, shrinking boxes around requested points, a tree on the window box.

A batch of cells is `Cells(lo, hi, depth, family, split, level)`: `(m, n)` corners, `(m,)` depth, family
(`SLICE`, `POINT`, `WINDOW`), `(m, n)` bool, the axes a split may bisect (a slice cell: its two plane axes; a
window cell: every axis; a point cell: none, its one child is the same centre at half the width), and `(m, n)`
int, how often each axis was halved.  Two split rules: `children` bisects every splittable axis at once
(quadtree on a plane, 2^n-tree on the window), `bisect` one chosen axis per cell (a k-d tree: two children).
Order is deterministic: children follow their parent's order, in the binary order of the split axes.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

SLICE, POINT, WINDOW = 0, 1, 2
FAMILIES = ("slice", "point", "window")


@dataclass
class Cells:
    lo: np.ndarray
    hi: np.ndarray
    depth: np.ndarray
    family: np.ndarray
    split: np.ndarray
    level: np.ndarray | None = None

    def __post_init__(self):
        if self.level is None:
            self.level = np.zeros(self.lo.shape, np.int64)

    @property
    def m(self) -> int:
        return self.lo.shape[0]

    @property
    def centre(self) -> np.ndarray:
        return 0.5 * (self.lo + self.hi)

    def take(self, idx) -> "Cells":
        return Cells(self.lo[idx], self.hi[idx], self.depth[idx], self.family[idx], self.split[idx], self.level[idx])

    @staticmethod
    def concat(parts: list["Cells"], n: int) -> "Cells":
        parts = [p for p in parts if p.m]
        if not parts:
            return empty(n)
        return Cells(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("lo", "hi", "depth", "family",
                                                                                 "split", "level")))


def empty(n: int) -> Cells:
    z = np.zeros((0, n))
    return Cells(z, z.copy(), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, n), bool))


def _grid(n: int, axes: list[int], window: float, grid: int, off: float) -> Cells:
    edges = np.linspace(-window, window, grid + 1)
    idx = np.array(list(itertools.product(range(grid), repeat=len(axes))), dtype=np.int64)
    m = idx.shape[0]
    lo, hi = np.full((m, n), -off), np.full((m, n), off)
    for k, a in enumerate(axes):
        lo[:, a], hi[:, a] = edges[idx[:, k]], edges[idx[:, k] + 1]
    split = np.zeros((m, n), bool)
    split[:, axes] = True
    return Cells(lo, hi, np.zeros(m, np.int64), np.zeros(m, np.int64), split)


def slice_cells(n: int, pair: tuple[int, int], window: float, grid: int, off_plane: float) -> Cells:
    """Root cells of the quadtree on the slice plane `pair`: a `grid x grid` tiling of `[-w, w]^2`, half-width
    `off_plane` in the other coordinates."""
    c = _grid(n, list(pair), window, grid, off_plane)
    c.family[:] = SLICE
    return c


def window_cells(n: int, window: float, grid: int) -> Cells:
    """Root cells of the 2^n-tree: a `grid^n` tiling of `[-w, w]^n`."""
    c = _grid(n, list(range(n)), window, grid, 0.0)
    c.family[:] = WINDOW
    return c


def point_cells(points: np.ndarray, half_width: float) -> Cells:
    """Boxes of half-width `half_width` around each requested point `(m, n)`."""
    P = np.asarray(points, float)
    m, n = P.shape
    return Cells(P - half_width, P + half_width, np.zeros(m, np.int64), np.full(m, POINT, np.int64),
                 np.zeros((m, n), bool))


def children(cells: Cells) -> Cells:
    """All children of every cell (see the module docstring), parents in order."""
    n = cells.lo.shape[1] if cells.lo.ndim == 2 else 0
    out = []
    for k in range(cells.m):
        lo, hi, axes = cells.lo[k], cells.hi[k], np.flatnonzero(cells.split[k])
        if axes.size == 0:  # a point cell: same centre, half the width
            c, w = 0.5 * (lo + hi), 0.25 * (hi - lo)
            clo, chi = (c - w)[None], (c + w)[None]
        else:
            mid = 0.5 * (lo + hi)
            bits = np.array(list(itertools.product((0, 1), repeat=axes.size)), dtype=bool)
            clo, chi = np.repeat(lo[None], bits.shape[0], 0), np.repeat(hi[None], bits.shape[0], 0)
            clo[:, axes] = np.where(bits, mid[axes], lo[axes])
            chi[:, axes] = np.where(bits, hi[axes], mid[axes])
        q = clo.shape[0]
        out.append(Cells(clo, chi, np.full(q, cells.depth[k] + 1), np.full(q, cells.family[k]),
                         np.repeat(cells.split[k][None], q, 0),
                         np.repeat((cells.level[k] + cells.split[k])[None], q, 0)))
    return Cells.concat(out, n)


def bisect(cells: Cells, axis: np.ndarray) -> Cells:
    """Two children per cell, halves along `axis[k]` `(m,)` (lower half first); cells in order."""
    m = cells.m
    if m == 0:
        return cells
    rows = np.arange(m)
    mid = cells.centre[rows, axis]
    lo, hi = np.repeat(cells.lo, 2, 0), np.repeat(cells.hi, 2, 0)
    r2, a2 = np.repeat(rows, 2), np.repeat(axis, 2)
    upper = np.tile([False, True], m)
    idx = np.arange(2 * m)
    hi[idx[~upper], a2[~upper]] = mid[r2[~upper]]
    lo[idx[upper], a2[upper]] = mid[r2[upper]]
    level = np.repeat(cells.level, 2, 0)
    level[idx, a2] += 1
    return Cells(lo, hi, np.repeat(cells.depth + 1, 2), np.repeat(cells.family, 2), np.repeat(cells.split, 2, 0),
                 level)
