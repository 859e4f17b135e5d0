"""`core_exit`: where the readout's segment to a state starts, a point of the verified core on the state's ray.

For each state x, a parameter `t in [0, 1)` with `t x` in the core, as far out as the search finds (the readout
certifies the segment `[t x, x]`, so a larger t means a shorter segment, never a different claim: any core
point will do).  Two searches:

* any region (`contains` only): the largest grid point `k / EXIT_GRID` with `t x` in the core, then
  `EXIT_REFINE` bisection steps towards the next grid point, keeping `t x` in the core;
* the proven boxes of a `FlowCertified` region (thousands of small boxes, possibly far from K along the ray):
  `BOX_GRID` points of every ray looked up at once in the region's `BoxIndex`, and for each box hit the ray's
  exact exit from that box (slab formula), checked with the same float comparisons `contains` makes.

A core made of parts (a `FlowCertified`, or a `Union` with one among its members): the grid of the first search
over the parts that are not box sets, the second search over each box set, the largest of those, then the
bisection of the first search over the whole core (it follows a chain of overlapping boxes out to within
`2^-EXIT_REFINE / EXIT_GRID` of its end).  A core without box sets gets the first search, as before.
"""

from __future__ import annotations

import numpy as np

from certroa.certificates.flow.region import FlowCertified
from certroa.regions import Region, Union

#: grid of the core-exit search along a ray (then bisection refines the last crossing)
EXIT_GRID, EXIT_REFINE = 32, 12
#: points per ray looked up in a box index (one lookup for all of them)
BOX_GRID = EXIT_GRID


def _grid_exit(contains, X: np.ndarray, grid_contains=None, refine=None) -> tuple[np.ndarray, np.ndarray]:
    """The first search of the module docstring: the grid with `grid_contains` (default `contains`), then
    `refine(t, found)` if given (it may move t further out, keeping `t x` in the core), then the bisection with
    `contains`."""
    m = X.shape[0]
    grid_contains = grid_contains or contains
    t = np.zeros(m)
    found = np.zeros(m, dtype=bool)
    for k in range(EXIT_GRID):
        tk = k / EXIT_GRID
        inside = grid_contains(X * tk) if m else found
        t = np.where(inside, tk, t)
        found |= inside
    if refine is not None:
        t, found = refine(t, found)
    hi = np.minimum(t + 1.0 / EXIT_GRID, 1.0)
    lo = t.copy()
    for _ in range(EXIT_REFINE):
        mid = 0.5 * (lo + hi)
        inside = contains(X * mid[:, None]) if m else found
        lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
    return lo, found


def box_exit(lo: np.ndarray, hi: np.ndarray, index, X: np.ndarray, grid: int = BOX_GRID):
    """`(t, found)` `(m,)`: the largest exit `t < 1` of the rays `t x` from the boxes `[lo_b, hi_b]` (`(P, n)`)
    that `index` (a `BoxIndex` of them) finds at `grid` points of each ray; `t x` lies in a box (exact
    comparisons), or `found` is False."""
    m, n = X.shape
    t = np.zeros(m)
    found = np.zeros(m, dtype=bool)
    if m == 0 or len(lo) == 0:
        return t, found
    T = np.arange(grid) / grid
    P = (X[:, None, :] * T[None, :, None]).reshape(-1, n)
    ids = index.find(P, P)
    hit = np.flatnonzero(ids >= 0)
    if hit.size == 0:
        return t, found
    row, b = hit // grid, ids[hit]
    x = X[row]
    with np.errstate(divide="ignore", invalid="ignore"):
        reach = np.where(x > 0, hi[b] / x, np.where(x < 0, lo[b] / x, np.inf))  # (hits, n): where each slab ends
    t_out = np.minimum(reach.min(axis=1), np.nextafter(1.0, 0.0))
    inside = np.all((lo[b] <= x * t_out[:, None]) & (x * t_out[:, None] <= hi[b]), axis=1)
    t_hit = np.where(inside, t_out, T[hit % grid])  # round-off put the exact exit outside: keep the grid point
    np.maximum.at(t, row, t_hit)
    found[row] = True
    return t, found


def core_parts(core: Region) -> tuple[list[Region], list[FlowCertified]]:
    """`(regions without boxes, box sets)` whose union is `core`."""
    if isinstance(core, FlowCertified):
        plain, boxes = core_parts(core.core)
        return plain, boxes + [core]
    if isinstance(core, Union):
        plain, boxes = [], []
        for member in core.members:
            p, b = core_parts(member)
            plain += p
            boxes += b
        return plain, boxes
    return [core], []


def core_exit(core: Region, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`(t, found)` `(m,)`: for each row x, a `t in [0, 1)` with `t x` in the core, as far out as the searches
    find (module docstring); `found` False where none is (the core does not hold the SEP)."""
    X = np.asarray(X, np.float64)
    plain, boxes = core_parts(core)
    if not boxes:
        return _grid_exit(core.contains, X)
    plain = list({id(r): r for r in plain}.values())

    def plain_contains(Y):  # the grid over the parts without boxes (each state tested until one part holds it)
        out = np.zeros(Y.shape[0], dtype=bool)
        for r in plain:
            rest = np.flatnonzero(~out)
            if rest.size:
                out[rest] = r.contains(Y[rest])
        return out

    def with_boxes(t, found):
        for f in boxes:
            tb, fb = box_exit(f.boxes["lo"], f.boxes["hi"], f.index, X)
            t = np.where(fb & (~found | (tb > t)), tb, t)
            found = found | fb
        return t, found

    return _grid_exit(core.contains, X, grid_contains=plain_contains, refine=with_boxes)
