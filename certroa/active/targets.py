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

Unstable side (`unstable_time`): the oracle decides `diverged` when a path leaves the `rho_max` ball, but a
`horizon` verdict (a pole slip that settles at a 2*pi-shifted SEP copy, or a path still moving at T_max) is only
reached at `T_max`, so its `y = -exp(-T_max / tau)` is ~0: the boundary's value, no negative evidence at all (Case
II, session 8: 976 of 7083 points of the final data, and the states next to them are 90 % of the readout's false
inclusion).  `far_exit` (default) times an unstable path instead by when it left the far box `[-r, r]^n` for the
last time (`far_exit_times`: the box on whose surface D_0's pseudo-negatives carry `y = -1`, `T = 0`, so the two
agree there); a path whose last recorded state is inside that box keeps its decision time.  The transform stays
continuous at the boundary (a path started next to it lingers there before it leaves).  `decision` keeps the
oracle's decision time (sessions 4-5).

Time scale of the unstable side (`unstable_scale`): a far-exit time is much shorter than an entry time (session
9: the median unstable query left the far box after 0.15 tau in Case II, 0.06 tau in Case III, so its target was
-0.86 / -0.94 while a stable query next to it had +0.37: a step at the boundary, which the SE kernel follows only
with a doubled outputscale).  `own` times the unstable side on its own scale `tau_u`, the median time of the
unstable queries (`entry_tau` of theirs), so the median query has `|y| = exp(-1)` on both sides; `stable`
(default) uses `tau` for both.  Measured (session 9, benchmarks/results/expansion.md): `own` moves the readout
along the same coverage / false-inclusion curve (Case II box coverage 0.53 -> 0.73, audit 6 -> 86 unstable of
25 000), so it is not the default.

Floor of the unstable side (`unstable_floor = f`): `y = -(f + (1 - f) exp(-T / tau_u))`, so an unstable state is
never closer to the boundary value 0 than `-f`.  Why: where the verified core reaches the ROA boundary (Case I: the
flow core covers 99 % of the truth) the stable side next to it carries `y = 1` (T = 0) and the unstable side,
whose paths linger there, `y ~ -0`; the SE fit of that step is ~1/2 at the boundary, above gamma, so the readout
claims a band beyond it (session 10, benchmarks/results/expansion.md).  `ExpansionSettings` uses f = 0.5; 0
(this function's default) keeps the transform above.
"""

from __future__ import annotations

import numpy as np

TARGETS = ("label", "entry_time")


def entry_tau(t_stable_queries: np.ndarray, fallback: float = 1.0) -> float:
    """`tau`: the median decision time of the stable queries (positive ones only), else `fallback`."""
    t = np.asarray(t_stable_queries, float)
    t = t[np.isfinite(t) & (t > 0)]
    return float(np.median(t)) if t.size else float(fallback)


def regression_targets(labels: np.ndarray, t_remaining: np.ndarray, kind: str, tau: float = 1.0,
                       tau_unstable: float | None = None, unstable_floor: float = 0.0) -> np.ndarray:
    """`(M,)` targets of `(M,)` 0/1 labels with the times still needed to decide them (module docstring);
    `tau_unstable` (default `tau`) is the time scale of the unstable side (`unstable_scale`); `unstable_floor`
    `f` in [0, 1) keeps the unstable side at most `-f`: `y = -(f + (1 - f) exp(-T / tau_u))` (0: as before)."""
    labels = np.asarray(labels, float)
    if kind == "label":
        return labels
    if kind != "entry_time":
        raise ValueError(f"unknown target {kind!r}; known: {TARGETS}")
    t = np.nan_to_num(np.asarray(t_remaining, float), nan=0.0)
    t = np.clip(t, 0.0, None)
    tau_u = tau if tau_unstable is None else tau_unstable
    f = float(unstable_floor)
    return np.where(labels > 0.5, np.exp(-t / tau), -(f + (1.0 - f) * np.exp(-t / tau_u)))


def far_exit_times(labels: np.ndarray, t_decide: np.ndarray, points: np.ndarray, point_t: np.ndarray,
                   point_from: np.ndarray, half_width: float) -> np.ndarray:
    """`(m,)` times of `m` trajectories for the `entry_time` target's unstable side (module docstring).

    Args:
        labels, t_decide: `(m,)` verdicts and decision times.  points, point_t, point_from: `(k, n)` recorded
            states of the paths (the oracle's inherited points), `(k,)` their times, `(k,)` their trajectory.
        half_width: `r` of the far box `[-r, r]^n`.

    For an unstable trajectory whose latest recorded state lies outside the box: the time of the first state of
    its final run of states outside it (sampled, so at most one sample spacing late); every other trajectory
    keeps `t_decide`.
    """
    out = np.asarray(t_decide, float).copy()
    points, point_t, point_from = np.asarray(points, float), np.asarray(point_t, float), np.asarray(point_from, int)
    if points.size == 0:
        return out
    outside = np.any(np.abs(points) > half_width, axis=1)
    for i in np.flatnonzero(np.asarray(labels) == 0):
        rows = np.flatnonzero((point_from == i) & np.isfinite(point_t))
        if rows.size == 0:
            continue
        rows = rows[np.argsort(point_t[rows], kind="stable")]
        out_i = outside[rows]
        if not out_i[-1]:
            continue
        inside = np.flatnonzero(~out_i)
        first = inside[-1] + 1 if inside.size else 0
        out[i] = min(out[i], float(point_t[rows[first]]))
    return out
