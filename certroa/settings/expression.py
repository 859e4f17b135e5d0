"""`ExpressionSettings` (the `[expression]` table): every number that changes `certroa.verify` (a user's V).

Budgets are verifier *cells* per call, never seconds, so the answer does not depend on the machine.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

from certroa.settings.base import Settings, ranged
from certroa.settings.certificate import MAX_CELLS, VerifierSettings


@dataclass(frozen=True)
class ExpressionSettings(Settings):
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

    table: ClassVar[str] = "expression"

    max_cells: int = ranged(MAX_CELLS, ge=1)
    initial_split: int = ranged(4, ge=1)
    max_depth: int = ranged(60, ge=0)
    rel_tol: float = ranged(0.03, gt=0)
    max_calls: int = ranged(30, ge=1)
    bracket_samples: int = ranged(20_000, ge=0)
    exclusion: Literal["sep", "none"] = "sep"
    second_order: bool = True
    seed: int = 0

    def verifier(self) -> VerifierSettings:
        return VerifierSettings(max_cells=int(self.max_cells), initial_split=int(self.initial_split),
                                max_depth=int(self.max_depth))
