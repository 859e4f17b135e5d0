"""`SOSSettings` (the `[sos]` table): every number that changes the SOS baseline (`certify_sos`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from certroa.settings.base import Settings, ranged
from certroa.settings.certificate import MAX_CELLS


@dataclass(frozen=True)
class SOSSettings(Settings):
    """SOS proposal (expanding interior) and its verification.

    Dimension-aware defaults (None: `resolved(n)` picks them from the state dimension n, so that a default
    `certroa run` stays affordable; measured on the 2-core machine, `benchmarks/results/sos.md`): n <= 2: degree 6,
    1e6 cells per verifier call, `verify_rel_tol` 0.03, `box_levels` (1, 1.5, 2.5) (Case I: ~11 s SDP, ~15 s
    verification); n >= 3: degree 2, 3e5 cells per call up to n = 4 and 2e5 above, `verify_rel_tol` 0.1, one box
    (Case II degree 2: 6 s SDP CPU, 260 s verification CPU at 3e5 cells; degree 4 did not finish in 25 min; Case
    III degree 2: 98 s SDP CPU, inconclusive at 2e5 cells per call).

    Attributes:
        degree: degree of the Lyapunov polynomial V(z) (even: 2, 4, 6, ...); None: by n (above).
        warm_start: run degrees 2, 4, ..., degree in turn, each started from the previous V (else from the
            lifted Lyapunov quadratic directly).
        iterations: V-s iterations at most per degree (each: gamma bisection, beta bisection, V step).
        bisection_steps: SDP feasibility solves per bisection (gamma and beta).
        stop_tol: stop when beta grows by less than this fraction in an iteration.
        eps: `l1 = l2 = eps sum_i z_i^2`, the strictness margins of positivity and decrease.
        max_gram: largest Gram block run; a program with a larger one is not solved (its sizes are reported).
        verify_max_cells: verifier cells per call (the sound check on the original trigonometric field); None: by n.
        verify_rel_tol: tolerance of the verifier's largest-level search; None: by n.
        box_levels: levels (multiples of the SOS level) whose sampled extent, times `box_margin`, makes the
            verifier's domain box D (in the angle coordinates for a network); the next is tried only when the
            proven level is within 10 % of D's sampled face minimum of V (limited by the box); None: by n.
        box_margin: growth of the sampled extent to the domain box.
        seed: seed of every sample (bracket, extent rays).
    """

    table: ClassVar[str] = "sos"

    degree: int | None = ranged(None, ge=2)
    warm_start: bool = True
    iterations: int = ranged(10, ge=0)
    bisection_steps: int = ranged(6, ge=1)
    stop_tol: float = ranged(0.01, ge=0)
    eps: float = ranged(1e-6, gt=0)
    max_gram: int = ranged(120, ge=1)
    verify_max_cells: int | None = ranged(None, ge=1)
    verify_rel_tol: float | None = ranged(None, gt=0)
    box_levels: tuple[float, ...] | None = ranged(None, gt=0)
    box_margin: float = ranged(1.25, ge=1)
    seed: int = 0

    def _relations(self) -> list[str]:
        out = []
        if self.degree is not None and self.degree % 2:
            out.append(f"degree must be even (2, 4, 6, ...), got {self.degree}")
        if self.box_levels is not None and not self.box_levels:
            out.append("box_levels must list at least one positive multiple of the SOS level")
        return out

    def resolved(self, n: int) -> "SOSSettings":
        """These settings with every None replaced by its dimension-aware default for state dimension n."""
        small = n <= 2
        auto = {"degree": 6 if small else 2,
                "verify_max_cells": MAX_CELLS if small else (300_000 if n <= 4 else 200_000),
                "verify_rel_tol": 0.03 if small else 0.1,
                "box_levels": (1.0, 1.5, 2.5) if small else (1.0,)}
        return self.override(**{k: v for k, v in auto.items() if getattr(self, k) is None})
