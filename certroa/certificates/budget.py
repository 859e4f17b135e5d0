"""Can a verifier call finish at this dimension?  The rule every Lyapunov stage asks before it spends anything.

A call of `verify_level` first covers its domain box with the grid of `initial_split^n` cells and must examine
each of them at least once before it could answer `verified`; the cells only multiply from there.  When that first
grid alone is larger than the call's cell budget `max_cells`, every call ends `inconclusive` (the verifier now says
so at once, `verifier.py`), so the stage cannot prove any level, however long it runs: the pipeline skips it with
this reason (status `skipped` in results.json and the report) instead of running it.  The rule reads only the
dimension and the budget, never the case: with the defaults (`initial_split` 4, `max_cells` 1e6) it allows
n <= 9 and skips n >= 10 (the 10-unit `ieee39`, n = 18, has `4^18 = 6.9e10` first cells).
"""

from __future__ import annotations

from certroa.settings import VerifierSettings


def first_grid_cells(n: int, settings: VerifierSettings) -> float:
    """Cells of a verifier call's first grid, `initial_split^n` (a float: it overflows nothing at large n)."""
    return float(settings.initial_split) ** int(n)


def unaffordable(n: int, settings: VerifierSettings, what: str = "the verifier") -> str | None:
    """None when a call of `verify_level` with `settings` can cover its first grid in R^n within its budget; else
    the reason, in words, with the numbers and what would change it."""
    cells = first_grid_cells(n, settings)
    if cells <= settings.max_cells:
        return None
    return (f"{what} cannot finish at n = {n}: a verifier call must examine its first grid of initial_split^n = "
            f"{settings.initial_split}^{n} = {cells:.3g} cells, more than its budget of max_cells = "
            f"{settings.max_cells} cells, so every call would end inconclusive (a larger max_cells or a smaller "
            "initial_split changes this)")
