"""The second-order validated step (`step2.py`) on its own, against high-precision reference solutions.

Large pendulum boxes (half-width 0.1, every second-order and cross term matters) at orders 2 and 4, with and
without the ball part, and boxes near the SEP followed long enough that the ball takes the errors over (its
radius grows from 0): every corner, centre and interior sample must lie in the set of every step
(`flow_reference`: the doubleton coordinates, or the ball around the box part).  The Lyapunov metric W is
checked by its defining property (the linearised flow contracts in `|W x|_2`), and `make_step` by what it builds.
Issue #20: kills the mutation gate's survivors in `step2.py`.
"""

import casadi as ca
import numpy as np
import pytest
from flow_reference import check_trace, sample_points

from certroa.certificates.flow import FlowSettings, SecondOrderStep, TargetSet, TaylorStep, TaylorTapes, integrate
from certroa.certificates.flow.step2 import lyapunov_metric, make_step
from certroa.systems import generic
from certroa.systems.interval import Interval


def pendulum():
    return generic(lambda x: ca.vertcat(x[1], -ca.sin(x[0]) - 0.5 * x[1]), 2, name="pendulum")


def run(system, step, centres, half, t_max, seed=0):
    lo, hi = centres - half, centres + half
    s = FlowSettings(order=step.order, t_max=t_max, width_limit=5.0, domain=8.0).resolve(system)
    pts, owner = sample_points(lo, hi, 30, np.random.default_rng(seed))
    out = integrate(step, TargetSet([]), lo, hi, s, trace=True)
    return out, check_trace(system, lo, hi, out, pts, owner)


@pytest.mark.parametrize(("order", "ball"), [(2, False), (4, False), (4, True)])
def test_second_order_step_encloses_reference_solutions(order, ball):
    system = pendulum()
    step = SecondOrderStep(TaylorTapes(system, order, second=True), metric=lyapunov_metric(system) if ball else None)
    centres = np.array([[-2.0, 3.6730], [1.0, 1.0], [2.0, -1.0]])
    _, counts = run(system, step, centres, 0.1, 1.5 if order > 2 else 0.4)
    assert counts["end_checks"] > 500


def test_the_ball_takes_over_near_the_sep():
    system = pendulum()
    step = SecondOrderStep(TaylorTapes(system, 4, second=True), metric=lyapunov_metric(system))
    centres = np.array([[0.3, 0.2], [-0.4, 0.3], [0.1, -0.5]])
    out, counts = run(system, step, centres, 0.03, 3.0, seed=1)
    assert counts["end_checks"] > 2000
    rho = np.concatenate([rec["set"].rho for rec in out.trace if rec["set"].rho is not None])
    assert np.any(rho > 0) and np.all(rho < 0.01)  # the ball part was used (and checked above), and stays small
    last = out.trace[-1]
    assert np.all(last["hull_hi"] - last["hull_lo"] < 0.05)   # the enclosures contract (width 0.06 at t = 0)
    # one step from the traced sets with every part in use (C, Q, B, the ball): per box, not per batch
    S = next(rec["set"] for rec in out.trace[::-1] if rec["set"].m > 1 and np.all(rec["set"].rho > 0))
    X, h = S.hull(), np.linspace(0.05, 0.15, S.m)
    Y, ok = step.apriori(X, h)
    assert ok.all()
    new, zr = step.advance(S, X, Y, h)
    for k in range(S.m):
        one, zk = step.advance(S.take([k]), Interval(X.lo[[k]], X.hi[[k]]), Interval(Y.lo[[k]], Y.hi[[k]]), h[[k]])
        assert zk[0] == zr[k]
        for name in ("xhat", "C", "B", "Q", "r_lo", "r_hi", "rho"):
            assert np.array_equal(getattr(one, name)[0], getattr(new, name)[k]), name


def test_lyapunov_metric_is_the_contracting_norm():
    system = pendulum()
    W = lyapunov_metric(system)
    A = np.asarray(system.A, float)
    M = W @ A @ np.linalg.inv(W)
    assert np.max(np.linalg.eigvalsh(M + M.T)) < 0               # d/dt |W x|^2 = x'(A'P + PA)x < 0
    P = W.T @ W                                                    # P = W'W solves A'P + PA = -k I, k > 0
    L = A.T @ P + P @ A
    assert np.allclose(L, L[0, 0] * np.eye(2), atol=1e-12) and L[0, 0] < 0
    assert abs(np.linalg.norm(W, 2) - 1) < 1e-12 and np.allclose(np.tril(W, -1), 0)

    class Unstable:
        A = np.array([[0.1, 1.0], [-1.0, 0.1]])

    assert lyapunov_metric(Unstable()) is None


def test_make_step_builds_the_step_of_the_settings():
    system = pendulum()
    s2 = FlowSettings(order=3, apriori_iters=5, apriori_inflate=0.25, backend="numpy").resolve(system)
    step = make_step(system, s2)
    assert type(step) is SecondOrderStep and step.order == 3 and step.tapes.second
    assert step.iters == 5 and step.inflate == 0.25 and step.tapes.backend == "numpy"
    assert np.array_equal(step.W, lyapunov_metric(system)) and np.allclose(step.Wi @ step.W, np.eye(2))
    s1 = FlowSettings(order=3, degree=1, apriori_iters=4, apriori_inflate=0.2).resolve(system)
    step = make_step(system, s1)
    assert type(step) is TaylorStep and step.order == 3 and not step.tapes.second
    assert step.iters == 4 and step.inflate == 0.2
    with pytest.raises(ValueError, match=r"SecondOrderStep needs TaylorTapes\(\.\.\., second=True\)"):
        SecondOrderStep(TaylorTapes(system, 3))
    assert SecondOrderStep(TaylorTapes(system, 3, second=True)).Wi is None
