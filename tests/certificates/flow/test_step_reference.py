"""The first-order validated step (`step.py`) on its own, against high-precision reference solutions.

`test_enclosures.py` runs the default second-order step; here `TaylorStep` (degree 1) takes the pendulum's
boxes of half-width 0.1 (large: the interval Jacobian `[S]` over the hull has a radius of order h w, so every
radius the step carries, `([S] C - C') r0`, `[S] B`, `[Q^-1]`, matters) at orders 2 and 4, and every corner,
centre and interior sample must lie in the doubleton coordinates `[r]` of every step (`flow_reference`, slack
1e-9).  A step of a box must not depend on the other boxes of the batch (the per-box determinism of issue #13).
Issue #20: kills the mutation gate's survivors in `step.py`.
"""

import casadi as ca
import numpy as np
import pytest
from flow_reference import check_trace, sample_points

from certroa.certificates.flow import FlowSettings, LohnerSet, TargetSet, TaylorStep, TaylorTapes, integrate
from certroa.systems import generic
from certroa.systems.interval import Interval


def pendulum():
    return generic(lambda x: ca.vertcat(x[1], -ca.sin(x[0]) - 0.5 * x[1]), 2, name="pendulum")


CENTRES = np.array([[-2.0, 3.6730], [1.0, 1.0], [2.0, -1.0]])


@pytest.mark.parametrize("order", [2, 4])
def test_first_order_step_encloses_reference_solutions(order):
    system = pendulum()
    lo, hi = CENTRES - 0.1, CENTRES + 0.1
    t_max = 2.0 if order > 2 else 0.8                               # order 2 takes short steps
    s = FlowSettings(order=order, degree=1, t_max=t_max, width_limit=5.0, domain=8.0).resolve(system)
    pts, owner = sample_points(lo, hi, 30, np.random.default_rng(0))
    out = integrate(TaylorStep(TaylorTapes(system, order)), TargetSet([]), lo, hi, s, trace=True)
    assert check_trace(system, lo, hi, out, pts, owner)["end_checks"] > 1000


def test_a_step_of_each_box_does_not_depend_on_the_batch():
    step = TaylorStep(TaylorTapes(pendulum(), 4))
    S = LohnerSet.from_boxes(CENTRES - np.array([0.1, 0.02]), CENTRES + np.array([0.1, 0.02]))
    S.C = S.C @ np.array([[1.0, 0.3], [-0.2, 1.0]])                 # a sheared set: C != B, columns unsorted
    S.r_lo, S.r_hi = np.full((3, 2), -1e-3), np.array([[2e-3, 1e-3], [1e-3, 3e-3], [1e-4, 1e-3]])
    X, h = S.hull(), np.array([0.05, 0.1, 0.2])
    Y, ok = step.apriori(X, h)
    assert ok.all()
    new, zr = step.advance(S, X, Y, h)
    z = step.remainder(Y, h)
    assert np.array_equal(zr, np.max(0.5 * (z.hi - z.lo), axis=1)) and np.all(zr > 0)
    assert len(set(zr.tolist())) == 3
    for k in range(3):
        one, zk = step.advance(S.take([k]), Interval(X.lo[[k]], X.hi[[k]]), Interval(Y.lo[[k]], Y.hi[[k]]), h[[k]])
        assert zk[0] == zr[k]
        for name in ("xhat", "C", "B", "r_lo", "r_hi", "r0_lo", "r0_hi"):
            assert np.array_equal(getattr(one, name)[0], getattr(new, name)[k]), name
