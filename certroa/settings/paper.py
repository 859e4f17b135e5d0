"""`PaperSettings`: the `[paper]` table, published numbers a case is compared with (absent: no paper columns).

The paper's cases carry the values of its Tables I, III and V; a user's own case has no `[paper]` table, so its
tables and figures show no paper column at all (nothing is looked up by the case's name).

    [paper]
    source = "Liu et al., IEEE Trans. Smart Grid, Table III (tab:roa_3mg)"
    queries = 220                                  # the paper's oracle query budget (optional)
    methods = ["lqr", "neural", "proposed"]        # the certroa method each published column is compared with
    columns = ["LQR", "Lipschitz", "Proposed"]     # the published column names
    slices = ["x1,x2", "x1,x3"]                    # one row per slice ...
    values = [[7.45, 8.83, 36.63], [4.21, 5.95, 15.63]]   # ... one entry per column (ROA size, % of the window)
    mean = [4.54, 5.86, 24.03]                     # the published mean row (not recomputed)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from certroa.settings.base import Settings, ranged
from certroa.settings.pipeline import METHODS


@dataclass(frozen=True)
class PaperSettings(Settings):
    """Published ROA sizes (% of each slice window) of a case, with where they come from.

    Attributes:
        source: citation of the table the values are taken from (printed under the tables).
        queries: the published oracle query budget (None: not stated).
        queries_note: how the paper states it, e.g. "fewer than 50" (printed with `queries`).
        methods: the certroa method of each published column (`lqr`, `quadratic`, `neural`, `proposed`).
        columns: the published column names, one per method (e.g. "Lipschitz" for certroa's `neural`).
        slices: slice names (`"x1,x3"`), one per row of `values`.
        values: `(len(slices), len(methods))` published per-slice values.
        mean: `(len(methods),)` published mean row (the paper's rounding, not recomputed here).
    """

    table: ClassVar[str] = "paper"

    source: str = ""
    queries: int | None = ranged(None, gt=0)
    queries_note: str = ""
    methods: tuple[str, ...] = ()
    columns: tuple[str, ...] = ()
    slices: tuple[str, ...] = ()
    values: tuple[tuple[float, ...], ...] = ranged((), ge=0, le=100)
    mean: tuple[float, ...] = ranged((), ge=0, le=100)

    @property
    def present(self) -> bool:
        """True when the case has published numbers to compare with."""
        return bool(self.methods)

    def value(self, method: str, slice_name: str | None = None) -> float | None:
        """The published number for certroa `method` on `slice_name` (None: the mean), or None if there is none."""
        if method not in self.methods:
            return None
        k = self.methods.index(method)
        if slice_name is None:
            return self.mean[k]
        return self.values[self.slices.index(slice_name)][k] if slice_name in self.slices else None

    def column(self, method: str) -> str | None:
        """The published column name compared with `method` (None if there is none)."""
        return self.columns[self.methods.index(method)] if method in self.methods else None

    def _relations(self) -> list[str]:
        out = []
        k = len(self.methods)
        if k and not self.source:
            out.append("source must say where the values come from (paper, table)")
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown:
            out.append(f"methods {unknown} are not certroa methods; use {list(METHODS)}")
        if len(self.columns) != k:
            out.append(f"columns must name one published column per method ({k}), got {len(self.columns)}")
        if len(self.mean) != k:
            out.append(f"mean must have one value per method ({k}), got {len(self.mean)}")
        if len(self.values) != len(self.slices):
            out.append(f"values must have one row per slice ({len(self.slices)}), got {len(self.values)}")
        bad = [i + 1 for i, row in enumerate(self.values) if len(row) != k]
        if bad:
            out.append(f"values rows {bad} must have one entry per method ({k})")
        return out

    @classmethod
    def _read(cls, table: dict, problems: list[str], n: int | None = None, **context) -> dict:
        """Slice names are checked against the state dimension `n` when it is known."""
        for s in table.get("slices", []) if isinstance(table.get("slices"), list) else []:
            try:
                a, b = (int(t.strip().lstrip("x")) for t in str(s).split(","))
            except ValueError:
                problems.append(f'[paper] slice {s!r} is not of the form "x1,x3"')
                continue
            if n is not None and not (1 <= a <= n and 1 <= b <= n and a != b):
                problems.append(f"[paper] slice {s!r} needs two different coordinates among x1..x{n}")
        return table
