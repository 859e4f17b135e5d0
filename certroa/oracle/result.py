"""`OracleResult`: labels of a batch of initial states, how and when each was decided, inherited points."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

#: How a label was decided.  `diverged`: left the rho_max ball (0).  `converged`: reached T_max inside the
#: eps_s ball (1).  `entered_certified`: entered the caller's verified safe region (1).  `horizon`: reached
#: T_max inside the rho_max ball but outside the eps_s ball, e.g. settled at a 2*pi-shifted SEP copy (0).
#: `external`: an external oracle returned a bare label without a trajectory.  `undefined`: the field is NaN or inf
#: at a state the trajectory reached (or at the initial state), e.g. an overflow inf - inf (0).
REASONS = ("diverged", "converged", "entered_certified", "horizon", "external", "undefined")


@dataclass
class OracleResult:
    """Oracle verdicts for `m` initial states.

    Attributes:
        labels: `(m,)` int8, 1 stable, 0 unstable (paper eq. oracle).
        reasons: `(m,)` str, one of `REASONS`.
        t_decide: `(m,)` float64, simulated time at which the verdict was reached (T_max for `converged`
            and `horizon`).
        inherited: `(k, n)` float64 states on stable trajectories (eq. inherit); never counted as queries.
        inherited_from: `(k,)` int64, row of the initial state each inherited point comes from.
        queries: number of initial states simulated (= m).
        settings: the oracle settings used (JSON-able dict, T_max resolved).
        stats: integration statistics (steps, f evaluations), informative only.
    """

    labels: np.ndarray
    reasons: np.ndarray
    t_decide: np.ndarray
    inherited: np.ndarray
    inherited_from: np.ndarray
    queries: int
    settings: dict
    stats: dict = field(default_factory=dict)

    @property
    def stable(self) -> np.ndarray:
        """`(m,)` bool view of the labels."""
        return self.labels == 1

    def reason_counts(self) -> dict[str, int]:
        return dict(Counter(self.reasons.tolist()))

    @classmethod
    def empty(cls, n: int, settings: dict) -> "OracleResult":
        return cls(np.zeros(0, np.int8), np.zeros(0, "<U17"), np.zeros(0), np.zeros((0, n)),
                   np.zeros(0, np.int64), 0, settings)

    @classmethod
    def concatenate(cls, parts: list["OracleResult"], n: int, settings: dict) -> "OracleResult":
        """Join chunk results in chunk order; `inherited_from` is shifted to rows of the whole batch."""
        if not parts:
            return cls.empty(n, settings)
        offsets = np.cumsum([0] + [p.queries for p in parts])
        stats: dict = {}
        for p in parts:
            for k, v in p.stats.items():
                stats[k] = stats.get(k, 0) + v
        return cls(
            labels=np.concatenate([p.labels for p in parts]).astype(np.int8),
            reasons=np.concatenate([p.reasons for p in parts]).astype("<U17"),
            t_decide=np.concatenate([p.t_decide for p in parts]).astype(np.float64),
            inherited=np.concatenate([p.inherited.reshape(-1, n) for p in parts]),
            inherited_from=np.concatenate(
                [p.inherited_from + o for p, o in zip(parts, offsets[:-1], strict=True)]).astype(np.int64),
            queries=int(offsets[-1]),
            settings=settings,
            stats=stats,
        )
