"""Checking a certificate on given states: which states a region claims, and which of those are really stable.

    >>> result = check_region(load_region("out/regions/proposed.npz"), X, system=load_case("case1"))
    >>> result.claimed            # (m,) bool: the region says "in the ROA"
    >>> result.claimed_unstable   # (m,) bool: claimed, but the oracle's simulation says unstable

States come as an `(m, n)` array or a file (`load_points`, `evaluation/points.py`: `.npy`, `.npz` with `X`,
`.csv`/`.txt` with an optional header of the state names; validated: shape, names, finite values).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from certroa.errors import ConfigError
from certroa.evaluation.points import load_points
from certroa.oracle import SimulationOracle

__all__ = ["CheckResult", "check_region", "load_points"]


@dataclass
class CheckResult:
    """Outcome of `check_region` on `m` states.

    Attributes:
        X: `(m, n)` the states checked.
        claimed: `(m,)` bool, `region.contains(X)`.
        labels: `(m,)` int8 oracle labels of the *claimed* states (1 stable, 0 unstable, -1 not simulated),
            or None when no oracle was used.
        queries: oracle simulations run (= number of claimed states, 0 without oracle).
    """

    X: np.ndarray
    claimed: np.ndarray
    labels: np.ndarray | None
    queries: int

    @property
    def claimed_unstable(self) -> np.ndarray:
        """`(m,)` bool: claimed by the region but labelled unstable (a false inclusion)."""
        if self.labels is None:
            return np.zeros_like(self.claimed)
        return self.claimed & (self.labels == 0)

    def summary(self) -> dict:
        d = {"states": int(self.claimed.size), "claimed": int(self.claimed.sum()), "queries": self.queries}
        if self.labels is not None:
            d["claimed_stable"] = int(np.sum(self.claimed & (self.labels == 1)))
            d["claimed_unstable"] = int(self.claimed_unstable.sum())
        return d


def check_region(region, X, system=None, oracle=None) -> CheckResult:
    """Which states `region` claims and, with an oracle, which claimed states are really stable.

    Args:
        region: a Region (e.g. from `certroa.load_region`).
        X: `(m, n)` SEP-shifted states, or a path accepted by `load_points`.
        system: if given (and no `oracle`), the case's `SimulationOracle` simulates the claimed states.
        oracle: any object with the Oracle contract `label(X) -> result.labels`.
    """
    if isinstance(X, (str, Path)):
        X = load_points(X, region.n)
    X = np.asarray(X, dtype=np.float64)
    if X.ndim == 1:
        X = X[None, :]
    if X.shape[1] != region.n:
        raise ConfigError(f"region {region.name!r} lives in R^{region.n}; the states have {X.shape[1]} columns")
    claimed = region.contains(X)
    if oracle is None and system is not None:
        oracle = SimulationOracle(system)
    if oracle is None:
        return CheckResult(X, claimed, None, 0)
    labels = np.full(X.shape[0], -1, dtype=np.int8)
    idx = np.flatnonzero(claimed)
    if idx.size:
        labels[idx] = np.asarray(oracle.label(X[idx]).labels, dtype=np.int8)
    return CheckResult(X, claimed, labels, int(idx.size))
