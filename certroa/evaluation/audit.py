"""Audit of a region: a Clopper-Pearson upper bound on the fraction of it that the oracle labels unstable.

    res = audit_region(region, oracle, samples=13_816, confidence=1 - 1e-6, seed=1)
    res.eps      # with confidence 1 - beta, at most this fraction of the region's volume is unstable

What it means, exactly.  Let `p` be the unstable fraction of the region: the share of its volume (uniform measure
on R) whose initial states the oracle labels unstable.  The audit draws N states independently and uniformly from
R (rejection sampling from `region.bounding_box()`, seeded), labels them with the oracle and counts the unstable
ones, k.  The one-sided Clopper-Pearson bound `eps = BetaInv(1 - beta; k + 1, N - k)` satisfies
`P(p <= eps) >= 1 - beta` over the draw of the samples.  It holds only if the region was fixed before the samples
were drawn and nothing that built it saw them (a fresh seed, never a seed of the expansion), and it is a
statement about the oracle's labels (the simulation's T_max / rho_max / eps_s rule), not a proof for the ODE:
a region with `eps = 1e-3` may still contain unstable states, on at most 0.1 % of its volume (with that
confidence).  With k = 0 the bound is `1 - beta^(1/N) <= ln(1/beta) / N`: N >= ln(1/beta) / eps samples reach
eps (13,816 for eps = 1e-3 at beta = 1e-6, `samples_needed`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.stats import beta as beta_dist

from certroa.errors import ConfigError
from certroa.evaluation.montecarlo import contains_batched


def clopper_pearson_upper(k: int, N: int, beta: float) -> float:
    """One-sided `1 - beta` Clopper-Pearson upper bound of a binomial proportion after k events in N trials."""
    if not 0 <= k <= N or N < 1:
        raise ConfigError(f"need 0 <= k <= N and N >= 1, got k={k}, N={N}")
    return 1.0 if k == N else float(beta_dist.ppf(1.0 - beta, k + 1, N - k))


def samples_needed(eps: float, beta: float) -> int:
    """`ceil(ln(1/beta) / eps)`: samples whose k = 0 audit reaches `eps` at confidence `1 - beta`."""
    return int(math.ceil(math.log(1.0 / beta) / eps))


def uniform_samples(region, count: int, rng: np.random.Generator, batch: int = 20_000,
                    max_draws: int = 50_000_000, max_empty_draws: int = 1_000_000) -> tuple[np.ndarray, int]:
    """`(X (count, n), drawn)`: `count` independent uniform states of `region` by rejection from its bounding box;
    `drawn` counts the box draws up to the last one accepted (`count / drawn` estimates the region's share of the
    box).  ConfigError after `max_draws` draws, or after `max_empty_draws` draws of which none was accepted (a
    region that fills almost none of its box, e.g. a thin 6-D set: stop early instead of drawing 5e7 states)."""
    box = region.bounding_box()
    if box is None:
        raise ConfigError(f"region {region.name!r} gives no bounding box: it cannot be sampled uniformly")
    lo, hi = (np.asarray(b, float) for b in box)
    out, got, drawn = [], 0, 0
    while got < count:
        if drawn >= max_draws or (got == 0 and drawn >= max_empty_draws):
            raise ConfigError(f"only {got} of {count} samples of {region.name!r} after {drawn} draws from its "
                              "bounding box: the region fills almost none of it")
        X = rng.uniform(lo, hi, size=(batch, lo.size))
        idx = np.flatnonzero(contains_batched(region, X))
        need = count - got
        drawn += batch if idx.size < need else int(idx[need - 1]) + 1
        out.append(X[idx[:need]])
        got += len(out[-1])
    return np.concatenate(out), drawn


@dataclass(frozen=True)
class AuditResult:
    """Outcome of `audit_region` (module docstring): `eps` bounds the unstable fraction at `confidence`."""

    region: str
    samples: int
    unstable: int
    confidence: float
    eps: float
    seed: int
    drawn: int
    volume_fraction_of_box: float
    reasons: dict

    def to_dict(self) -> dict:
        return asdict(self)

    def summary(self) -> str:
        return (f"{self.region}: {self.unstable} unstable of {self.samples} uniform samples -> the unstable fraction "
                f"is <= {self.eps:.3g} with confidence {self.confidence:.6g} (Clopper-Pearson, seed {self.seed})")


def audit_region(region, oracle, samples: int, confidence: float = 1 - 1e-6, seed: int = 0,
                 safe_region=None) -> AuditResult:
    """Draw `samples` uniform states of `region`, label them with `oracle` and bound the unstable fraction.

    Args:
        region: the (fixed) region under audit.  oracle: any Oracle (`label(X, safe_region=)`).
        samples: N.  confidence: `1 - beta`.  seed: the sampling seed (must not have been used to build the region).
        safe_region: a verified region for the oracle's early stable exit that is not part of what is audited
            (e.g. the foundation's SEP neighbourhood), or None (every trajectory to T_max).
    """
    if int(samples) < 1:
        raise ConfigError(f"the audit needs at least one sample, got {samples}")
    if not 0 < confidence < 1:
        raise ConfigError(f"confidence must lie in (0, 1), got {confidence}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 2024]))
    X, drawn = uniform_samples(region, int(samples), rng)
    res = oracle.label(X, safe_region=safe_region)
    k = int(np.sum(np.asarray(res.labels) == 0))
    reasons = res.reason_counts() if hasattr(res, "reason_counts") else {}
    return AuditResult(region.name, int(samples), k, float(confidence),
                       clopper_pearson_upper(k, int(samples), 1.0 - confidence), int(seed), int(drawn),
                       float(samples) / drawn, reasons)
