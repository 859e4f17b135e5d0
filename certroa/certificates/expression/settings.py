"""`ExpressionSettings`: every number that changes `certroa.verify` (a user's V through the sound verifier).

Budgets are verifier *cells* per call, never seconds, so the answer does not depend on the machine.  The lead moves
this beside the other stage settings (`certroa/settings/`) after the layout refactor.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from certroa.certificates.verifier import VerifierSettings
from certroa.errors import ConfigError


@dataclass(frozen=True)
class ExpressionSettings:
    """Budget and search tolerances of `verify_expression`.

    Attributes:
        max_cells: cells one verifier call may examine (then inconclusive).
        initial_split: cells per axis of the verifier's initial grid on the domain box.
        max_depth: bisections below an initial cell.
        rel_tol: the largest-level search stops when `(c_hi - V(0)) / (c_lo - V(0)) <= 1 + rel_tol`.
        max_calls: verifier calls of one largest-level search at most.
        bracket_samples: uniform samples of the domain (and as many on its faces) whose sampled decrease and face
            limits bound the search from above (a search bound only; nothing sampled is claimed); 0: none.
        exclusion: "sep" (`sep_neighbourhood(system)`, the verified SEP ellipsoid) or "none".
        second_order: Taylor-form Lie bound with the interval Hessian of `grad V . f` (else natural bound only).
        seed: seed of the bracket samples.
    """

    max_cells: int = 1_000_000
    initial_split: int = 4
    max_depth: int = 60
    rel_tol: float = 0.03
    max_calls: int = 30
    bracket_samples: int = 20_000
    exclusion: str = "sep"
    second_order: bool = True
    seed: int = 0

    def __post_init__(self):
        if self.max_cells < 1 or self.initial_split < 1 or self.max_depth < 0 or self.max_calls < 1:
            raise ConfigError("expression: max_cells, initial_split, max_calls >= 1 and max_depth >= 0")
        if self.bracket_samples < 0 or not self.rel_tol > 0:
            raise ConfigError("expression: bracket_samples >= 0 and rel_tol > 0")
        if self.exclusion not in ("sep", "none"):
            raise ConfigError(f"expression.exclusion must be 'sep' or 'none', got {self.exclusion!r}")

    def verifier(self) -> VerifierSettings:
        return VerifierSettings(max_cells=int(self.max_cells), initial_split=int(self.initial_split),
                                max_depth=int(self.max_depth))

    def as_dict(self) -> dict:
        return asdict(self)
