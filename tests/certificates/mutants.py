"""Deliberately unsound cell tests (`SoundCellTest` with one step broken), for the mutation tests only.

Each is passed to `verify_level(..., cell_test=...)`; its verdicts record its name, so a region built from
them is of kind `reference`, never `verified`.
"""

import numpy as np

from certroa.certificates import SoundCellTest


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
