"""`EvaluationSettings`: where a case is evaluated (the `[evaluation]` table; paper Section IV, docs/model.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from certroa.settings.base import Settings, ranged


@dataclass(frozen=True)
class EvaluationSettings(Settings):
    """Where a case is evaluated.

    Attributes:
        window: half-width w of every 2-D slice window `[-w, w]^2` and of the box `[-w, w]^n`.
        samples: Monte-Carlo samples per slice window.
        slices: coordinate pairs `(i, j)` (0-based) that make up the slice tables; empty: every pair (the
            `System` fills them in).  In a case file: `"all"` or a list such as `["x1,x2", "x1,x3"]`.
    """

    table: ClassVar[str] = "evaluation"

    window: float = ranged(0.8, gt=0)
    samples: int = ranged(100_000, ge=1)
    slices: tuple[tuple[int, int], ...] = ranged((), ge=0)

    @staticmethod
    def slice_name(pair: tuple[int, int]) -> str:
        return f"x{pair[0] + 1},x{pair[1] + 1}"

    @classmethod
    def _read(cls, table: dict, problems: list[str], n: int | None = None, **context) -> dict:
        """`slices = "all"` or `["x1,x3", ...]` (1-based names) -> 0-based pairs, checked against `n` if known."""
        slices = table.get("slices", "all")
        if slices == "all":
            table.pop("slices", None)
            return table
        if not isinstance(slices, list):
            problems.append('[evaluation] slices must be "all" or a list such as ["x1,x2", "x1,x3"]')
            table.pop("slices")
            return table
        pairs = []
        for s in slices:
            try:
                a, b = (int(t.strip().lstrip("x")) - 1 for t in str(s).split(","))
            except ValueError:
                problems.append(f'[evaluation] slice {s!r} is not of the form "x1,x3"')
                continue
            if n is not None and not (0 <= a < n and 0 <= b < n and a != b):
                problems.append(f"[evaluation] slice {s!r} needs two different coordinates among x1..x{n}")
                continue
            pairs.append((a, b))
        table["slices"] = tuple(pairs)
        return table
