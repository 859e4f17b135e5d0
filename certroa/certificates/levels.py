"""Rigorous level sets: the largest level the verifier proves, and a guaranteed `min_{||x|| = R} V`.

`largest_level` brackets then bisects (geometrically) on c; every level it returns was *proven* by
`verify_level` (the claim is monotone in c only for the verifier's outcome, so the answer is the largest
proven level found, not a supremum).  `level_on_sphere_lower_bound` is branch and bound over cells meeting
the sphere: `min v_lo` over the surviving cells is a guaranteed lower bound of `min_{||x||=R} V(x)`, the level
`c*` for which `{V <= c*}` (its connected part around the SEP) cannot leave a verified ball `B_R`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from certroa.certificates.candidate import Candidate
from certroa.certificates.cells import grid, split
from certroa.certificates.verifier import Verdict, verify_level
from certroa.errors import ConfigError
from certroa.settings import VerifierSettings


@dataclass
class LevelResult:
    """`c` the largest proven level (0.0 if none), `verdict` its verdict, `history` `[(c, status, s), ...]`."""

    c: float
    verdict: Verdict | None
    history: list = field(default_factory=list)
    time_s: float = 0.0


def largest_level(system, candidate: Candidate, *, c_init: float, exclude=None, domain=None, rel_tol: float = 0.02,
                  max_iter: int = 40, settings: VerifierSettings | None = None,
                  c_upper: float | None = None, cell_test=None, executor=None) -> LevelResult:
    """Largest c in a geometric bisection that `verify_level` proves.

    Args:
        c_init: first level tried (e.g. the exclusion's size in V units, or a sampled guess).
        rel_tol: stop when `c_hi / c_lo <= 1 + rel_tol`.
        max_iter: verifier calls at most.
        c_upper: optional level treated as not provable without a call (e.g. a sampled decrease limit, above
            which a state with `Vdot >= 0` is known): the search stays below it.  Only the search is bounded;
            every level returned is still proven.
        cell_test: the verifier's cell-test strategy (default: the production `SoundCellTest`).
        executor: where each call's cells are classified (`verify_level`; None: this process).
    """
    if not c_init > 0 or not rel_tol > 0:
        raise ConfigError("largest_level needs c_init > 0 and rel_tol > 0")
    if c_upper is not None and not c_upper > 0:
        raise ConfigError("largest_level: c_upper must be > 0")
    t0 = time.perf_counter()
    settings = VerifierSettings() if settings is None else settings
    hist, best = [], (0.0, None)
    lo, hi = 0.0, (np.inf if c_upper is None else float(c_upper))
    c_init = c_init if hi == np.inf else min(float(c_init), hi / (1 + 2 * rel_tol))
    c = float(c_init)
    for _ in range(max_iter):
        v = verify_level(system, candidate, c, exclude=exclude, domain=domain, settings=settings, cell_test=cell_test,
                         executor=executor)
        hist.append((c, v.status, round(v.time_s, 3)))
        if v.verified:
            lo, best = c, (c, v)
        else:
            hi = c
        if hi < np.inf and lo > 0 and hi / lo <= 1 + rel_tol:
            break
        c = 2 * c if hi == np.inf else (c / 4 if lo == 0 else np.sqrt(lo * hi))
        if lo == 0 and c < c_init * 1e-8:
            break
    return LevelResult(best[0], best[1], hist, time.perf_counter() - t0)


def level_on_sphere_lower_bound(candidate: Candidate, R: float, *, initial_split: int = 4, rel_tol: float = 1e-3,
                                max_rounds: int = 40, max_cells: int = 2_000_000) -> tuple[float, float]:
    """Guaranteed lower bound `lb <= min_{||x||_2 = R} V(x)`, and an attained upper value `ub` (`ub >= min`).

    Branch and bound: cells of a grid on `[-R, R]^n` that meet the sphere; a cell whose `v_lo` exceeds the
    best value found at a sphere point cannot hold the minimum and is dropped; the others are bisected.
    """
    if not R > 0:
        raise ConfigError("the sphere radius R must be positive")
    n = candidate.n
    lo, hi = grid(-R * np.ones(n), R * np.ones(n), initial_split)
    ub, lb = np.inf, -np.inf
    for _ in range(max_rounds):
        near = np.linalg.norm(np.clip(0.0, lo, hi), axis=1)
        far = np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi)), axis=1)
        meet = (near <= R * (1 + 1e-12)) & (far >= R * (1 - 1e-12))
        lo, hi = lo[meet], hi[meet]
        z = 0.5 * (lo + hi)
        nz = np.linalg.norm(z, axis=1)
        pts = z[nz > 0] * (R / nz[nz > 0])[:, None]
        if pts.size:
            ub = min(ub, float(candidate.value(pts).min()))
        v_lo = candidate.cell_bounds(lo, hi).v_lo
        lb = float(v_lo.min())  # NaN when any v_lo is NaN (no bound there): then no lower bound at all
        lb = -np.inf if lb != lb else lb
        keep = ~(v_lo > ub)  # a cell with a NaN bound may hold the minimum: keep it
        lo, hi = lo[keep], hi[keep]
        if ub - lb <= rel_tol * abs(ub) or 2 * lo.shape[0] > max_cells:
            break
        lo, hi = split(lo, hi)
    return lb, ub
