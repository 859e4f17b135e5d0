"""A NaN anywhere in a bound ("no bound", see `systems.interval`) can never prove a cell, drop it, or prune it."""

from __future__ import annotations

import numpy as np
import pytest
from mutants import NaNValueBelow

from certroa.certificates import lqr_matrix, sep_neighbourhood
from certroa.certificates.candidate import CellBounds
from certroa.certificates.levels import level_on_sphere_lower_bound
from certroa.certificates.quadratic.candidate import QuadraticCandidate
from certroa.certificates.verifier import verify_level
from certroa.settings import VerifierSettings
from certroa.systems.generic import from_equations

SMALL = VerifierSettings(max_cells=30_000, max_depth=12)


class _NaNBounds(QuadraticCandidate):
    """Test-only mutant: every rigorous bound is NaN on the cells whose centre has `x1 > 0`."""

    def _mask(self, lo, hi):
        return 0.5 * (lo[:, 0] + hi[:, 0]) > 0

    def value_bounds(self, lo, hi):
        a, b = super().value_bounds(lo, hi)
        m = self._mask(lo, hi)
        return np.where(m, np.nan, a), np.where(m, np.nan, b)

    def bounds_and_lie(self, system, lo, hi, level=None, exclude=None, lie=True):
        cb, direct = super().bounds_and_lie(system, lo, hi, level, exclude, lie)
        m = self._mask(lo, hi)
        nan = lambda v: np.where(m, np.nan, v)  # noqa: E731
        return CellBounds(nan(cb.v_lo), nan(cb.v_hi), nan(cb.grad_sup), nan(cb.hess_sup)), \
            (None if direct is None else nan(direct))


@pytest.fixture(scope="module")
def pendulum():
    return from_equations(["x2", "-sin(x1) - 0.5*x2"], name="pendulum")


def test_nan_bounds_never_verify(pendulum):
    P = lqr_matrix(pendulum)
    E = sep_neighbourhood(pendulum)
    c = 0.5
    assert verify_level(pendulum, QuadraticCandidate(P), c, exclude=E, settings=SMALL).verified  # sound baseline
    assert not verify_level(pendulum, _NaNBounds(P), c, exclude=E, settings=SMALL).verified


class _NoBox:
    def sublevel_box(self, c):  # force the face check of an explicit domain
        return None


class _NoBoxQuadratic(_NoBox, QuadraticCandidate):
    pass


class _NoBoxNaN(_NoBox, _NaNBounds):
    pass


def test_nan_on_the_domain_faces_is_not_a_proof_of_v_above_c(pendulum):
    P, c = lqr_matrix(pendulum), 0.5
    E = sep_neighbourhood(pendulum)
    lo, hi = QuadraticCandidate(P).sublevel_box(c)
    domain = (1.5 * lo, 1.5 * hi)
    assert verify_level(pendulum, _NoBoxQuadratic(P), c, exclude=E, domain=domain, settings=SMALL).verified
    v = verify_level(pendulum, _NoBoxNaN(P), c, exclude=E, domain=domain, settings=SMALL)
    assert not v.verified and v.domain_boundary


@pytest.mark.parametrize("term", ["(x1 + 0.5)**2.5 - 0.5**2.5", "sqrt(x1 + 0.5) - sqrt(0.5)"])
def test_field_undefined_on_part_of_the_set_is_never_verified(term):
    """`(x1 + 0.5)**2.5` and `sqrt(x1 + 0.5)` are undefined for x1 < -0.5 (NaN in the model): cells there have no
    enclosure of f.  (Before, `**2.5` went through `exp(2.5 log x)` with `log(negative) = -inf`, a tight wrong
    enclosure [0, 0], and the unit disk was verified.)"""
    s = from_equations([f"-x1 + 0.1*({term})", "-x2"], name="half_defined")
    cand = QuadraticCandidate(np.eye(2))
    E = sep_neighbourhood(s, rho=0.3)
    assert verify_level(s, cand, 0.2, exclude=E, settings=SMALL).verified  # the set stays in x1 > -0.45
    for c in (0.5, 1.0):  # the set reaches x1 = -0.71 / -1
        assert not verify_level(s, cand, c, exclude=E, settings=SMALL).verified


def test_sphere_bound_keeps_cells_with_nan_values():
    lb, ub = level_on_sphere_lower_bound(NaNValueBelow(np.diag([1.0, 4.0])), 1.0)
    assert lb == -np.inf and ub >= 1.0
    lb_ok, _ = level_on_sphere_lower_bound(QuadraticCandidate(np.diag([1.0, 4.0])), 1.0)
    assert 0.99 <= lb_ok <= 1.0
