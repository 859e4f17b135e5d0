"""`SoundCellTest`: the steps of the verifier's cell test that decide how much margin a cell needs.

The verifier proves `g = grad V . f < 0` on a cell with centre z from `g_hi(z) + L_g r < 0`, with

    L_g = sup||Hess V|| sup||f|| + sup||grad V|| sup||Df||       (`lipschitz`, all l2 norms over the cell)
    r   = ||hi - lo||_2 / 2                                       (`covering_radius`, the l2 covering radius)

since `|g(x) - g(z)| <= L_g ||x - z||_2 <= L_g r` on the cell; and no cell is accepted without such a bound
(`accepted_unproven`: none; the SEP is handled by the verified exclusion set).  These three steps are methods so
that the mutation tests (tests/certificates/mutants.py) can break one of them and show that the soundness
checks catch it.  A verdict records the strategy's `name`; only `"production"`, this class itself, makes a
region of kind `verified`.
"""

from __future__ import annotations

import numpy as np

from certroa.errors import ConfigError

PRODUCTION = "production"


class SoundCellTest:
    """The sound cell test (module docstring); the verifier's default strategy."""

    name = PRODUCTION

    def lipschitz(self, hess_sup: np.ndarray, grad_sup: np.ndarray, f_sup: np.ndarray,
                  df_sup: np.ndarray) -> np.ndarray:
        """`(m,)` Lipschitz constants `L_g` of `g = grad V . f` over each cell, from the `(m,)` suprema of
        `||Hess V||`, `||grad V||`, `||f||` and `||Df||` there (product rule)."""
        return hess_sup * f_sup + grad_sup * df_sup

    def covering_radius(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """`(m,)` l2 distance from each cell's centre to its farthest point (the norm of `L_g`)."""
        return 0.5 * np.linalg.norm(hi - lo, axis=1)

    def accepted_unproven(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """`(m,)` bool: cells accepted without a bound; none (the SEP's cells are left to the exclusion set)."""
        return np.zeros(lo.shape[0], bool)


def strategy_name(cell_test: SoundCellTest) -> str:
    """The name a verdict records; a subclass may not pass itself off as the production strategy."""
    if type(cell_test) is not SoundCellTest and cell_test.name == PRODUCTION:
        raise ConfigError(f"{type(cell_test).__name__} changes the cell test; give it a name other than "
                          f"{PRODUCTION!r}")
    return str(cell_test.name)
