"""Mutation test: the expression candidate's Lie bound without its Lagrange remainder (the `q(h, [Hess g]) / 2` term)
verifies a level that the soundness battery refutes.  The mutant is a test-only subclass; production has no switch.

Purpose-built system: `f(x) = -(1 - a exp(-|x - p|^2 / w^2)) x` (smooth), p = (0.6, 0.6) a vertex of the verifier's
initial grid on D = [-1.2, 1.2]^2.  With `V = |x|^2`, `Vdot = -2 |x|^2 (1 - a e(x))` is positive only on the small
disk `a e(x) > 1` around p (radius `w sqrt(ln a)`); there f points away from the SEP, the disk's boundary is a
curve of equilibria, so the disk and its radial shadow do not reach the SEP.  Away from p the bump is invisible
to the value and slope of g at cell centres (e^-18 at the first centres), so a first-order form proves every
cell; only the interval Hessian of g over the cell sees the bump.
"""

import casadi as ca
import numpy as np
import pytest

from certroa.certificates import sep_neighbourhood, verify_level
from certroa.certificates.expression import ExpressionCandidate
from certroa.regions import QuadraticSublevel
from certroa.systems import generic
from certroa.testing import oracle_labels, region_samples, sampled_lie

P0, A, W = (0.6, 0.6), 3.0, 0.06


class NoRemainder(ExpressionCandidate):
    """MUTANT: the Taylor form of g without its second-order remainder (unsound)."""

    def _quadratic_term(self, h, H):
        return np.zeros(h.shape[0])


class _Boxed:
    """`{x in D : V(x) <= c}` of a candidate without `sublevel_box` (duck-typed region for the samplers)."""

    def __init__(self, candidate, c, box):
        self.candidate, self.c, self.n = candidate, float(c), candidate.n
        self._box = (np.asarray(box[0], float), np.asarray(box[1], float))

    def bounding_box(self):
        return self._box

    def contains(self, X):
        X = np.atleast_2d(np.asarray(X, float))
        inside = np.all((X >= self._box[0]) & (X <= self._box[1]), axis=1)
        return inside & (self.candidate.value(X) <= self.c)


def bump_system():
    def f(x):
        e = A * ca.exp(-((x[0] - P0[0]) ** 2 + (x[1] - P0[1]) ** 2) / W**2)
        return ca.vertcat(-x[0] * (1 - e), -x[1] * (1 - e))
    return generic(f, 2, name="bump")


@pytest.fixture(scope="module")
def setup():
    system = bump_system()
    return system, sep_neighbourhood(system), (-1.2 * np.ones(2), 1.2 * np.ones(2))


def _V(x):
    return x[0] ** 2 + x[1] ** 2


def test_dropped_remainder_verifies_a_level_the_battery_refutes(setup):
    system, E, dom = setup
    mutant = verify_level(system, NoRemainder(system, _V), 1.0, exclude=E, domain=dom)
    assert mutant.status == "verified"
    region = QuadraticSublevel(np.eye(2), 1.0, name="mutated", kind="probabilistic", status="estimated")
    X = region_samples(region, 2000, seed=0)
    labels = np.asarray(oracle_labels(system, X).labels)
    assert np.sum(labels != 1) > 0  # states in the disk and its shadow stop on the curve of equilibria
    assert np.all(np.linalg.norm(X[labels != 1] - P0, axis=1) < 0.5)  # all near the bump
    cand = ExpressionCandidate(system, _V)
    _, lie = sampled_lie(system, cand, region_samples(_Boxed(cand, 1.0, dom), 4000, seed=0), E)
    assert np.sum(lie >= 0) > 0
    correct = verify_level(system, cand, 1.0, exclude=E, domain=dom)
    assert correct.status == "refuted"
    assert np.all(np.linalg.norm(correct.counterexamples - P0, axis=1) < W * np.sqrt(np.log(A)))
