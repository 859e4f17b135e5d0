"""The first-order validated step (`step.py`) on its own, against high-precision reference solutions.

`test_enclosures.py` runs the default second-order step; here `TaylorStep` (degree 1) takes the pendulum's
boxes of half-width 0.1 (large: the interval Jacobian `[S]` over the hull has a radius of order h w, so every
radius the step carries, `([S] C - C') r0`, `[S] B`, `[Q^-1]`, matters) at orders 2 and 4, and every corner,
centre and interior sample must lie in the doubleton coordinates `[r]` of every step (`flow_reference`, slack
1e-9).  A step of a box must not depend on the other boxes of the batch (the per-box determinism of issue #13).
The a-priori enclosure is checked on a linear field with exact solutions, at steps that need one, two and three
Picard iterations and at steps where it must fail.  Issue #20: kills the mutation gate's survivors in `step.py`.
"""

import casadi as ca
import numpy as np
import pytest
from flow_reference import check_trace, sample_points

from certroa.certificates.flow import FlowSettings, LohnerSet, TargetSet, TaylorStep, TaylorTapes, integrate
from certroa.certificates.flow import rigorous as rg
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


class Linear:
    """`x1' = x1`, `x2' = -x2` (exact flow `(x1 e^t, x2 e^-t)`): the parts of a `System` that `TaylorTapes` reads
    (a `System` needs a stable equilibrium, which this field lacks)."""

    n, name, twice_differentiable = 2, "saddle", True

    def __init__(self):
        self.x_sym = ca.SX.sym("x", 2)
        self.f_expr = ca.vertcat(self.x_sym[0], -self.x_sym[1])


def test_apriori_enclosure_holds_the_exact_solutions_or_fails():
    step = TaylorStep(TaylorTapes(Linear(), 2))            # 3 Picard iterations, 10 % inflation (defaults)
    # h = 0.05, 0.2, 0.4 pass after 1, 2 and 3 iterations (0.6 would need 5); h = 2 can never pass (h L > 1)
    h = np.array([0.05, 0.2, 0.4, 0.6, 2.0])
    lo, hi = np.ones((5, 2)), np.full((5, 2), 1.1)
    Y, ok = step.apriori(Interval(lo, hi), h)
    assert ok.dtype == bool and ok.tolist() == [True, True, True, False, False]
    grow, decay = np.exp(h) * (1 + 1e-15), np.exp(-h) * (1 - 1e-15)   # every solution for t in [0, h]
    assert np.all(Y.lo[ok, 0] <= lo[ok, 0]) and np.all(Y.hi[ok, 0] >= hi[ok, 0] * grow[ok])
    assert np.all(Y.lo[ok, 1] <= lo[ok, 1] * decay[ok]) and np.all(Y.hi[ok, 1] >= hi[ok, 1])
    # the box that needs three iterations is still iterated when it is the last one left
    _, ok2 = step.apriori(Interval(lo[1:3], hi[1:3]), h[1:3])
    assert ok2.tolist() == [True, True]


def test_the_fallback_basis_keeps_the_step_sound(monkeypatch):
    """Where the enclosed inverse of Q fails (never seen in practice) the step uses B' = I, whose inverse is exact."""
    real = rg.orthogonal_inverse

    def failing(Q):
        Mc, Mr, ok = real(Q)
        ok = ok.copy()
        ok[::2] = False
        return Mc, Mr, ok

    monkeypatch.setattr(rg, "orthogonal_inverse", failing)
    system = pendulum()
    lo, hi = CENTRES - 0.05, CENTRES + 0.05
    s = FlowSettings(order=4, degree=1, t_max=1.0, width_limit=5.0, domain=8.0).resolve(system)
    pts, owner = sample_points(lo, hi, 10, np.random.default_rng(1))
    out = integrate(TaylorStep(TaylorTapes(system, 4)), TargetSet([]), lo, hi, s, trace=True)
    assert check_trace(system, lo, hi, out, pts, owner)["end_checks"] > 200
    assert any(np.array_equal(rec["set"].B[0], np.eye(2)) for rec in out.trace[1:])


def test_a_box_carried_in_the_error_part_is_enclosed_after_one_step():
    """The whole box in `B r` (C = 0, r0 = 0): the nonlinearity then enters only through `([S] B) r`, so the
    radius of `[S]` over the hull must reach `r'`; reference solutions from the box's corners and interior at
    t = h lie in `xhat' + B' [r']` (slack 1e-12)."""
    from flow_reference import reference

    system = pendulum()
    step = TaylorStep(TaylorTapes(system, 4))
    lo, hi = CENTRES - 0.1, CENTRES + 0.1
    S = LohnerSet.from_boxes(lo, hi)
    S.r_lo, S.r_hi = S.r0_lo.copy(), S.r0_hi.copy()
    S.C, S.r0_lo, S.r0_hi = np.zeros_like(S.C), np.zeros_like(S.r0_lo), np.zeros_like(S.r0_hi)
    X, h = S.hull(), np.full(3, 0.1)
    Y, ok = step.apriori(X, h)
    assert ok.all()
    new, _ = step.advance(S, X, Y, h)
    pts, owner = sample_points(lo, hi, 30, np.random.default_rng(2))
    x = reference(system, pts, 0.1)(0.1)
    coords = np.einsum("mij,mj->mi", np.linalg.inv(new.B[owner]), x - new.xhat[owner])
    assert np.all(coords >= new.r_lo[owner] - 1e-12) and np.all(coords <= new.r_hi[owner] + 1e-12)
