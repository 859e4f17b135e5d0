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
from soundness import CandidateSublevel, battery, decrease_battery

from certroa.certificates import sep_neighbourhood, verify_level
from certroa.certificates.expression import ExpressionCandidate
from certroa.regions import QuadraticSublevel
from certroa.systems import generic

P0, A, W = (0.6, 0.6), 3.0, 0.06


class NoRemainder(ExpressionCandidate):
    """MUTANT: the Taylor form of g without its second-order remainder (unsound)."""

    def _quadratic_term(self, h, H):
        return np.zeros(h.shape[0])


class _Boxed(CandidateSublevel):
    """`{V <= c}` of a candidate without `sublevel_box`: the verifier's domain box D bounds it."""

    def __init__(self, candidate, c, box):
        self.candidate, self.c, self.n, self._box = candidate, float(c), candidate.n, box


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
    res = battery(system, region, n=2000, seed=0)
    assert res.n_unstable > 0  # states in the disk and its shadow stop on the curve of equilibria
    assert np.all(np.linalg.norm(res.X[res.labels != 1] - P0, axis=1) < 0.5)  # all near the bump
    cand = ExpressionCandidate(system, _V)
    dec = decrease_battery(system, cand, _Boxed(cand, 1.0, dom), E, n=4000, seed=0)
    assert dec.n_violating > 0
    correct = verify_level(system, cand, 1.0, exclude=E, domain=dom)
    assert correct.status == "refuted"
    assert np.all(np.linalg.norm(correct.counterexamples - P0, axis=1) < W * np.sqrt(np.log(A)))
