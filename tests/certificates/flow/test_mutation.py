"""Region-level mutation test: with the Taylor remainder dropped (a mutated step object passed to
`certify_flow`, never a switch in production code) the certifier proves a box that the oracle refutes.

Purpose-built system: `x' = eps (|x|^2 - 1) x + omega J x` (eps = 0.2, omega = 3): a stable focus whose ROA is the
open unit disk (the circle r = 1 is an unstable limit cycle), with fast rotation.  The box around (1.03, 0) lies
outside the cycle: every state in it spirals out.  The mutant drops the remainder `h^p f^[p](Y)` and with it the
a-priori enclosure, which only serves the remainder (and existence over the step).  Its step control then sees no
error and takes h = h_max; the order-4 Taylor polynomial of a rotation by theta = omega h = 0.9 shrinks radii by
about 2 % per step, more than the outward drift (0.4 % per step), so the mutated enclosure spirals into the SEP
ellipsoid.  The correct certifier keeps both, its steps stay small, and the box is refused.
"""

import casadi as ca
import numpy as np
import pytest

from certroa.certificates import sep_neighbourhood
from certroa.certificates.flow import FlowSettings, SecondOrderStep, TaylorStep, TaylorTapes, certify_flow
from certroa.oracle import SimulationOracle
from certroa.systems import generic
from certroa.systems.interval import Interval


def spiral_system(eps=0.2, omega=3.0):
    def f(x):
        s = x[0] ** 2 + x[1] ** 2
        return ca.vertcat(eps * (s - 1.0) * x[0] - omega * x[1], eps * (s - 1.0) * x[1] + omega * x[0])
    return generic(f, 2, name="spiral")


def dropped_remainder(base):
    """Mutant of a step class: no remainder term, and no a-priori enclosure (every step 'succeeds' with Y = X)."""

    class DroppedRemainder(base):
        def remainder(self, Y, h):
            return Interval(np.zeros_like(Y.lo))

        def apriori(self, X, h):
            return X, np.ones(X.lo.shape[0], bool)

    return DroppedRemainder


@pytest.mark.parametrize("degree", [1, 2])
def test_dropped_remainder_certifies_an_unstable_box(degree):
    system = spiral_system()
    K = sep_neighbourhood(system)
    s = FlowSettings(order=4, degree=degree, h0=0.15, h_max=0.3, t_max=60.0, point_width=0.005, point_depth=0,
                     probe=False, width_limit=1.0)
    P = np.array([[1.03, 0.0]])
    base = SecondOrderStep if degree == 2 else TaylorStep
    mutant = certify_flow(system, K, s, slices=None, points=P, progress=False,
                          step=dropped_remainder(base)(TaylorTapes(system, 4, second=degree == 2)))
    correct = certify_flow(system, K, s, slices=None, points=P, progress=False)
    assert mutant.n_boxes == 1 and correct.n_boxes == 0
    lo, hi = mutant.boxes["lo"][0], mutant.boxes["hi"][0]
    X = np.random.default_rng(0).uniform(lo, hi, (50, 2))
    labels = SimulationOracle(system).label(X, safe_region=K).labels
    assert np.all(labels == 0)          # the oracle refutes the whole box
    assert np.all(mutant.contains(X))   # ... which the mutated certifier claimed
