"""What the GP regresses: the bare 0/1 label (paper) or a continuous transform of the oracle's decision time.

`label`: `y = 1{stable}` (paper eq. indicator).  A step: a stationary SE kernel can only follow it with a short
length scale, and then needs dense data everywhere inside the ROA for sigma to fall below `(1 - gamma) / beta`.

`entry_time` (a Zubov-type transform of the time the oracle needed to decide, which every trajectory gives for
free): with `T(x)` the time from `x` until its trajectory entered the verified core (stable) or left the
`rho_max` ball (unstable),

    y(x) = +exp(-T(x) / tau)  if stable,        y(x) = -exp(-T(x) / tau)  if unstable,

so `y = 1` in the core, `y -> 0` from both sides at the ROA boundary (a trajectory started close to the boundary
lingers near it, `T ~ ln(1/d) / lambda_u` at distance d, so `|y| ~ d^(1 / (lambda_u tau))`: continuous across it),
and `y = -1` far out.  `tau` is the median decision time of the stable queries (`entry_tau`), so the transform
adapts to the case's time scale; the readout level gamma is on this scale (`mu - beta sigma >= gamma`, gamma > 0:
only states the GP bounds away from the zero crossing).  States without a known time (bare external labels) get
`T = 0` (`y = +-1`).  A stable trajectory that settled without entering the core (`converged` at T_max) gets its
remaining time to T_max, an underestimate of y.
"""

from __future__ import annotations

import numpy as np

TARGETS = ("label", "entry_time")


def entry_tau(t_stable_queries: np.ndarray, fallback: float = 1.0) -> float:
    """`tau`: the median decision time of the stable queries (positive ones only), else `fallback`."""
    t = np.asarray(t_stable_queries, float)
    t = t[np.isfinite(t) & (t > 0)]
    return float(np.median(t)) if t.size else float(fallback)


def regression_targets(labels: np.ndarray, t_remaining: np.ndarray, kind: str, tau: float = 1.0) -> np.ndarray:
    """`(M,)` targets of `(M,)` 0/1 labels with the times still needed to decide them (module docstring)."""
    labels = np.asarray(labels, float)
    if kind == "label":
        return labels
    if kind != "entry_time":
        raise ValueError(f"unknown target {kind!r}; known: {TARGETS}")
    t = np.nan_to_num(np.asarray(t_remaining, float), nan=0.0)
    mag = np.exp(-np.clip(t, 0.0, None) / tau)
    return np.where(labels > 0.5, mag, -mag)
