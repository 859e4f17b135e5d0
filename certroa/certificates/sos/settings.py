"""`SOSSettings`: every number that changes the SOS baseline (`certify_sos`).  The lead moves it to
`certroa/settings/` after the layout refactor."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from certroa.errors import ConfigError


@dataclass(frozen=True)
class SOSSettings:
    """SOS proposal (expanding interior) and its verification.

    Attributes:
        degree: degree of the Lyapunov polynomial V(z) (even: 2, 4, 6, ...).
        warm_start: run degrees 2, 4, ..., degree in turn, each started from the previous V (else from the
            lifted Lyapunov quadratic directly).
        iterations: V-s iterations at most per degree (each: gamma bisection, beta bisection, V step).
        bisection_steps: SDP feasibility solves per bisection (gamma and beta).
        stop_tol: stop when beta grows by less than this fraction in an iteration.
        eps: `l1 = l2 = eps sum_i z_i^2`, the strictness margins of positivity and decrease.
        max_gram: largest Gram block run; a program with a larger one is not solved (its sizes are reported).
        verify_max_cells: verifier cells per call (the sound check on the original trigonometric field).
        verify_rel_tol: tolerance of the verifier's largest-level search.
        box_levels: levels (multiples of the SOS level) whose sampled extent, times `box_margin`, makes the
            verifier's domain box D (in the angle coordinates for a network); the next is tried only when the
            proven level is within 10 % of D's sampled face minimum of V (limited by the box).
        box_margin: growth of the sampled extent to the domain box.
        seed: seed of every sample (bracket, extent rays).
    """

    degree: int = 4
    warm_start: bool = True
    iterations: int = 10
    bisection_steps: int = 6
    stop_tol: float = 0.01
    eps: float = 1e-6
    max_gram: int = 120
    verify_max_cells: int = 1_000_000
    verify_rel_tol: float = 0.03
    box_levels: tuple = (1.0, 1.5, 2.5)
    box_margin: float = 1.25
    seed: int = 0

    def __post_init__(self):
        if self.degree < 2 or self.degree % 2:
            raise ConfigError(f"sos.degree must be an even integer >= 2, got {self.degree}")
        if self.iterations < 0 or self.bisection_steps < 1 or self.max_gram < 1 or self.verify_max_cells < 1:
            raise ConfigError("sos: iterations >= 0, bisection_steps, max_gram, verify_max_cells >= 1")
        if not (self.eps > 0 and self.stop_tol >= 0 and self.box_margin >= 1 and self.verify_rel_tol > 0):
            raise ConfigError("sos: eps > 0, stop_tol >= 0, box_margin >= 1, verify_rel_tol > 0")
        if not self.box_levels or any(not b > 0 for b in self.box_levels):
            raise ConfigError("sos.box_levels must be positive multiples of the SOS level")

    def as_dict(self) -> dict:
        d = asdict(self)
        d["box_levels"] = list(self.box_levels)
        return d
