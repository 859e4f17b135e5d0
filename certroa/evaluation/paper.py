"""The paper's published ROA sizes (% of each slice window), Tables I, III and V, for side-by-side tables.

Columns: `lqr` (LQR quadratic certificate), `lipschitz` (the Lipschitz-certified neural base ROA, certroa's
`neural` method) and `proposed` (GP expansion).  The paper reports no optimised-quadratic column and never
a ground truth.  Query budgets: < 50 (Case I), 220 (Cases II, III).
"""

from __future__ import annotations

#: paper column -> certroa method it is compared with
PAPER_COLUMN_OF_METHOD = {"lqr": "lqr", "neural": "lipschitz", "proposed": "proposed"}

_CASE2 = {  # Table III (tab:roa_3mg): LQR, Lipschitz, Proposed
    "x1,x2": (7.45, 8.83, 36.63), "x1,x3": (4.21, 5.95, 15.63), "x1,x4": (4.41, 2.39, 30.39),
    "x2,x3": (4.26, 2.64, 23.77), "x2,x4": (4.47, 6.00, 23.96), "x3,x4": (2.41, 9.36, 13.81),
}
_CASE3 = {  # Table V (tab:roa_4mg)
    "x1,x2": (2.56, 0.91, 23.88), "x1,x3": (3.19, 0.62, 21.22), "x1,x4": (1.84, 2.94, 9.88),
    "x1,x5": (1.67, 6.59, 13.76), "x1,x6": (2.15, 9.40, 12.09), "x2,x3": (2.83, 0.77, 41.18),
    "x2,x4": (0.86, 0.71, 8.01), "x2,x5": (0.89, 1.56, 12.75), "x2,x6": (1.15, 2.83, 11.59),
    "x3,x4": (0.84, 0.33, 6.87), "x3,x5": (0.90, 0.79, 11.15), "x3,x6": (1.41, 1.66, 11.31),
    "x4,x5": (2.22, 13.96, 23.28), "x4,x6": (3.33, 6.32, 21.18), "x5,x6": (3.16, 11.21, 38.77),
}
_COLS = ("lqr", "lipschitz", "proposed")

#: case -> column -> {"slices": {slice: pct}, "mean_pct": published mean}
PAPER: dict[str, dict[str, dict]] = {
    "case1": {c: {"slices": {"x1,x2": v}, "mean_pct": v} for c, v in zip(_COLS, (2.23, 13.80, 44.63), strict=True)},
    "case2": {c: {"slices": {s: v[k] for s, v in _CASE2.items()}, "mean_pct": m}
              for k, (c, m) in enumerate(zip(_COLS, (4.54, 5.86, 24.03), strict=True))},
    "case3": {c: {"slices": {s: v[k] for s, v in _CASE3.items()}, "mean_pct": m}
              for k, (c, m) in enumerate(zip(_COLS, (1.93, 4.04, 17.80), strict=True))},
}
PAPER_QUERIES = {"case1": 50, "case2": 220, "case3": 220}


def paper_value(case: str, method: str, slice_name: str | None = None) -> float | None:
    """The paper's number for certroa `method` on `case` (a slice, or the mean if `slice_name` is None)."""
    col = PAPER_COLUMN_OF_METHOD.get(method)
    if col is None or case not in PAPER:
        return None
    entry = PAPER[case][col]
    return entry["mean_pct"] if slice_name is None else entry["slices"].get(slice_name)
