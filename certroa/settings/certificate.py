"""`CertificateSettings` (the `[certificate]` table) and `VerifierSettings` (one verifier call).

`CertificateSettings` holds every number that changes the quadratic certificates (LQR and optimised); the
verifier settings of each call are built from it (`verifier()`).  Every budget is a number of verifier *cells*,
never seconds, so the same settings give the same certificate on any machine (a wall-clock limit would make
the answer depend on machine speed and load).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from certroa.settings.base import Settings, ranged

#: verifier cells one call may examine, the one default of every verifier budget of a quadratic certificate
MAX_CELLS = 1_000_000


@dataclass(frozen=True)
class VerifierSettings(Settings):
    """Budget and tolerances of `verify_level`.

    Attributes:
        initial_split: cells per axis of the initial grid on the domain (`initial_split^n` cells).
        max_depth: bisections allowed below an initial cell (each halves its longest edge).
        max_cells: total cells examined before giving up (inconclusive).
        batch: cells bounded per vectorised batch.
        use_lie_upper: also use the candidate's direct Lie-derivative bound (min-combined).
        roundoff: relative slack on `|grad V(z)| . |f(z)|` covering float64 round-off of grad V at centres.
        max_counterexamples: counterexample states kept in the verdict.
        contract: shrink each cell to the candidate's box around `cell ∩ {V <= c}` first (`Candidate.contract`).
        multipliers: pass the level and the exclusion to the candidate's `lie_upper`, which may then bound Vdot
            on `cell ∩ {V <= c} \\ E` only (per-cell S-procedure multipliers, e.g. the neural candidate's).
    """

    table: ClassVar[str] = "verifier"

    initial_split: int = ranged(4, ge=1)
    max_depth: int = ranged(60, ge=0)
    max_cells: int = ranged(MAX_CELLS, ge=1)
    batch: int = ranged(100_000, ge=1)
    use_lie_upper: bool = True
    roundoff: float = ranged(1e-12, ge=0)
    max_counterexamples: int = ranged(64, ge=0)
    contract: bool = True
    multipliers: bool = True


@dataclass(frozen=True)
class CertificateSettings(Settings):
    """Budget and tolerances of `certify_quadratic` and of the optimised quadratic's SDP.

    Attributes:
        max_cells: cells one verifier call may examine before it answers inconclusive (counts as not verified).
        rel_tol: the level bisection stops when `c_hi / c_lo <= 1 + rel_tol`.
        max_calls: verifier calls of one bisection at most.
        bracket_samples: samples of the sampled decrease limit that brackets the bisection from above
            (`optimised.sampled_level`; a search bound, never a proof); 0 disables the bracket.
        sdp_rounds: SDP rounds of the optimised quadratic (`optimise_quadratic`).
        seed: seed of the bracket samples and of the SDP samples.
    """

    table: ClassVar[str] = "certificate"

    max_cells: int = ranged(MAX_CELLS, ge=1)
    rel_tol: float = ranged(0.03, gt=0)
    max_calls: int = ranged(40, ge=1)
    bracket_samples: int = ranged(20_000, ge=0)
    sdp_rounds: int = ranged(8, ge=1)
    seed: int = 0

    def verifier(self, **kw) -> VerifierSettings:
        """The `VerifierSettings` of every call (cell budget `max_cells`; `kw` sets the other fields)."""
        return VerifierSettings(max_cells=int(self.max_cells), **kw)
