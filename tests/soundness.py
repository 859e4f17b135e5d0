"""Shared soundness battery: a certified region must contain no state the oracle labels unstable.

`battery(system, region)` draws `n` uniform samples of the region (rejection from its bounding box, seeded)
and labels them with `certroa.oracle.SimulationOracle`.  The oracle's early "stable" exit uses only an
*independently* verified set (`sep_neighbourhood(system)` by default), never the region under test.
Every certificate's tests call `assert_sound`; the mutation tests call `battery` and expect failures.
`decrease_battery` is a second, separate check (see its comment block): `Vdot >= 0` at uniform samples of a
verified level minus its exclusion refutes the verifier's decrease claim itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certroa.regions import Ball, Box, QuadraticSublevel, Union


@dataclass
class BatteryResult:
    X: np.ndarray  # (n, dim) samples of the region
    labels: np.ndarray  # (n,) 1 stable
    reasons: np.ndarray

    @property
    def n_unstable(self) -> int:
        return int(np.sum(self.labels != 1))


def bounding_box(region) -> tuple[np.ndarray, np.ndarray]:
    """`(lo, hi)` enclosing the region (exact for ellipsoids, balls and boxes; hull for unions)."""
    if hasattr(region, "bounding_box"):
        return region.bounding_box()
    if isinstance(region, QuadraticSublevel):
        half = np.sqrt(region.c * np.diag(np.linalg.inv(region.P)))
        return -half, half
    if isinstance(region, Ball):
        return region.center - region.radius, region.center + region.radius
    if isinstance(region, Box):
        return region.lo, region.hi
    if isinstance(region, Union):
        boxes = [bounding_box(m) for m in region.members]
        return np.min([b[0] for b in boxes], 0), np.max([b[1] for b in boxes], 0)
    raise TypeError(f"no bounding box for {type(region).__name__}; give the region a bounding_box() method")


def region_samples(region, n: int = 10_000, seed: int = 0, max_draws: int = 10**8) -> np.ndarray:
    """`(n, dim)` uniform samples of the region by rejection from its bounding box."""
    rng = np.random.default_rng(seed)
    lo, hi = bounding_box(region)
    out, drawn = [], 0
    while sum(len(o) for o in out) < n:
        if drawn > max_draws:
            raise RuntimeError("rejection sampling accepts too rarely; region much smaller than its box")
        X = rng.uniform(lo, hi, (200_000, lo.size))
        drawn += X.shape[0]
        out.append(X[region.contains(X)])
    return np.concatenate(out)[:n]


def battery(system, region, n: int = 10_000, seed: int = 0, safe_region="sep") -> BatteryResult:
    """Label `n` uniform samples of `region` with the simulation oracle (see module docstring)."""
    from certroa.certificates import sep_neighbourhood
    from certroa.oracle import SimulationOracle

    X = region_samples(region, n, seed)
    safe = sep_neighbourhood(system) if safe_region == "sep" else safe_region
    res = SimulationOracle(system).label(X, safe_region=safe)
    return BatteryResult(X, np.asarray(res.labels), np.asarray(res.reasons))


def assert_sound(system, region, n: int = 10_000, seed: int = 0) -> BatteryResult:
    """The battery must find no unstable sample in a region of kind verified."""
    assert region.kind == "verified" and region.status == "verified"
    r = battery(system, region, n, seed)
    assert r.X.shape[0] == n
    assert r.n_unstable == 0, \
        f"{r.n_unstable} of {n} samples of {region.name} are unstable, e.g. {r.X[r.labels != 1][:3]}"
    return r


# -- second check: the Lyapunov decrease condition at the same uniform samples ---------------------------------
# A `verified` verdict of `verify_level(system, candidate, c, exclude=E)` claims `Vdot = grad V . f < 0` on
# `{V <= c} \ E`.  A sample of that set with `Vdot >= 0` refutes the claim as directly as an unstable label
# refutes "in the ROA" (the ROA conclusion rests on the decrease condition), and it is a check the oracle cannot
# make: a set can lie in the ROA while the certificate's decrease claim on it is false.  Used by the mutation tests
# where the purpose-built system is globally stable, so only the decrease claim can be refuted.


class CandidateSublevel:
    """Duck-typed region `{x : V(x) <= c}` of a candidate, for `region_samples` (`contains`, `bounding_box`).

    The bounding box is the candidate's rigorous `sublevel_box(c)` (it must have one)."""

    def __init__(self, candidate, c: float):
        self.candidate, self.c, self.n = candidate, float(c), candidate.n
        box = candidate.sublevel_box(self.c)
        if box is None:
            raise TypeError("CandidateSublevel needs a candidate with sublevel_box")
        self._box = (np.asarray(box[0], float), np.asarray(box[1], float))

    def bounding_box(self):
        return self._box

    def contains(self, X):
        return self.candidate.value(np.atleast_2d(np.asarray(X, float))) <= self.c


@dataclass
class DecreaseResult:
    X: np.ndarray  # (m, dim) samples of region \ exclude
    lie: np.ndarray  # (m,) float64 Vdot = grad V . f at the samples

    @property
    def violating(self) -> np.ndarray:
        return self.lie >= 0

    @property
    def n_violating(self) -> int:
        return int(np.sum(self.violating))


def decrease_battery(system, candidate, region, exclude=None, n: int = 10_000, seed: int = 0) -> DecreaseResult:
    """Sample `n` uniform states of `region` (same sampler as `battery`), drop those in `exclude` (the
    verifier's exclusion set, or None), and evaluate `Vdot = candidate.lie(system, X)` (float64) at the rest.

    `n_violating` counts samples with `Vdot >= 0`: each one contradicts "Vdot < 0 on region minus exclude"."""
    X = region_samples(region, n, seed)
    if exclude is not None:
        X = X[~exclude.contains(X)]
    return DecreaseResult(X, np.asarray(candidate.lie(system, X), np.float64))
