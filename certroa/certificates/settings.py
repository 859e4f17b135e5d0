"""`CertificateSettings`: every number that changes the quadratic certificates (LQR and optimised).

A case file may set any field in its `[certificate]` table (`System.settings["certificate"]`); explicit keyword
arguments to `CertificateSettings.for_system` win.  Every budget is a number of verifier *cells*, never seconds,
so the same settings give the same certificate on any machine (a wall-clock limit would make the answer
depend on machine speed and load).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from certroa.certificates.verifier import VerifierSettings
from certroa.errors import ConfigError
from certroa.stage_table import stage_table


@dataclass(frozen=True)
class CertificateSettings:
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

    max_cells: int = 1_000_000
    rel_tol: float = 0.03
    max_calls: int = 40
    bracket_samples: int = 20_000
    sdp_rounds: int = 8
    seed: int = 0

    def __post_init__(self):
        if self.max_cells < 1 or self.max_calls < 1 or self.sdp_rounds < 1 or self.bracket_samples < 0:
            raise ConfigError("certificate: max_cells, max_calls, sdp_rounds >= 1 and bracket_samples >= 0")
        if not self.rel_tol > 0:
            raise ConfigError(f"certificate.rel_tol must be > 0, got {self.rel_tol}")

    @classmethod
    def for_system(cls, system, **overrides) -> "CertificateSettings":
        """Defaults, then the case file's `[certificate]` table, then `overrides` (None values ignored)."""
        return replace(cls(), **stage_table(system, "certificate", cls, overrides))

    def verifier(self, **kw) -> VerifierSettings:
        """The `VerifierSettings` of every call (cell budget `max_cells`, no wall-clock limit)."""
        return VerifierSettings(max_cells=int(self.max_cells), **kw)

    def as_dict(self) -> dict:
        return asdict(self)
