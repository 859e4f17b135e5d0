"""Trajectory inheritance (paper eq. inherit, extended): which recorded states of a trajectory are handed back.

Every state on a trajectory shares its initial state's verdict: the trajectory from `x(t_j)` is the tail of the
one from `x0`.  So points of a stable trajectory are stable (paper eq. inherit) and points of an unstable one are
unstable: exactly for `diverged` (the tail leaves the rho_max ball, sooner), and as the conservative reading for
`horizon` (the tail had not settled by the horizon; a pole slip that settles at a 2*pi-shifted SEP copy never
does).  Unstable points are handed back only on request (`n_traj_unstable`); they are never queries.

Spacing: `k` points evenly spaced in arc length along the recorded path (the initial state excluded), so a fast
early swing and the slow final approach get points in proportion to the distance they cover, not to the time
spent (a time grid puts most points in the slow spiral next to the SEP and one or two on a diverging path).
"""

from __future__ import annotations

import numpy as np


def arclength_pick(x0: np.ndarray, P: np.ndarray, k: int) -> np.ndarray:
    """Indices (sorted, unique) of up to `k` rows of the path `P` `(c, n)` that follows `x0` `(n,)`, evenly
    spaced in arc length: the row whose cumulative length is nearest each of `L/k, 2L/k, ..., L`."""
    c = P.shape[0]
    if c == 0 or k <= 0:
        return np.zeros(0, np.int64)
    if c <= k:
        return np.arange(c)
    seg = np.linalg.norm(np.diff(np.vstack([x0[None], P]), axis=0), axis=1)
    cum = np.cumsum(seg)
    if not cum[-1] > 0:
        return np.array([c - 1])
    targets = cum[-1] * np.arange(1, k + 1) / k
    idx = np.clip(np.searchsorted(cum, targets), 0, c - 1)
    lower = np.clip(idx - 1, 0, c - 1)
    closer = np.abs(cum[lower] - targets) < np.abs(cum[idx] - targets)
    return np.unique(np.where(closer, lower, idx))


def per_label_count(label: int, n_traj: int, n_traj_unstable: int) -> int:
    """Points handed back for a trajectory with this verdict."""
    return n_traj if label == 1 else n_traj_unstable


def inherited_from_path(x0: np.ndarray, t: np.ndarray, traj: np.ndarray, label: int, reason: str, k: int,
                        n_traj: int, n_traj_unstable: int) -> tuple[np.ndarray, np.ndarray] | None:
    """`(points (c, n), times (c,))` handed back from one recorded path `traj` `(T, n)` at times `t` `(T,)` that
    starts at `x0` and was decided at sample `k` (`label_trajectory`), or None when none are: the deciding
    sample is kept for a stable path (it entered the safe region or settled) and for `horizon`, dropped for a
    diverged one (it lies on or beyond the rho_max sphere); the initial state is never handed back."""
    count = per_label_count(label, n_traj, n_traj_unstable)
    last = k + 1 if (label == 1 or reason == "horizon") else k
    if count <= 0 or last <= 1:
        return None
    ts, Xs = np.asarray(t, np.float64)[1:last], np.asarray(traj, np.float64)[1:last]
    pick = arclength_pick(x0, Xs, count)
    return Xs[pick], ts[pick]
