"""Deliberately unsound cell tests (`SoundCellTest` with one step broken), for the mutation tests only, and
test-only candidates with a planted defect.

Each cell test is passed to `verify_level(..., cell_test=...)`; its verdicts record its name, so a region built
from them is of kind `reference`, never `verified`.
"""

import numpy as np

from certroa.certificates import QuadraticCandidate, SoundCellTest
from certroa.certificates.candidate import CellBounds


class NaNValueBelow(QuadraticCandidate):
    """Test-only candidate: no value bound (NaN) on the cells whose centre has |x2| < 0.3."""

    def cell_bounds(self, lo, hi):
        cb = super().cell_bounds(lo, hi)
        v_lo = np.where(np.abs(0.5 * (lo[:, 1] + hi[:, 1])) < 0.3, np.nan, cb.v_lo)
        return CellBounds(v_lo, cb.v_hi, cb.grad_sup, cb.hess_sup)


class DropHessian(SoundCellTest):
    """`L_g` without `sup||Hess V|| sup||f||`: misses the change of grad V along the cell."""

    name = "drop_hessian"

    def lipschitz(self, hess_sup, grad_sup, f_sup, df_sup):
        return grad_sup * df_sup


class LinfRadius(SoundCellTest):
    """The l2 Lipschitz constant with the l-inf half-width: an unsound norm pairing (sqrt(n) too small)."""

    name = "linf_radius"

    def covering_radius(self, lo, hi):
        return 0.5 * np.max(hi - lo, axis=1)


class SkipSepCells(SoundCellTest):
    """Zero margin at the SEP: cells containing it are accepted unproven, no exclusion set needed."""

    name = "skip_sep_cells"

    def accepted_unproven(self, lo, hi):
        return np.all((lo <= 0) & (hi >= 0), axis=1)


MUTANTS = {m.name: m for m in (DropHessian, LinfRadius, SkipSepCells)}
