"""The second-order validated step (`step2.py`) on its own, against high-precision reference solutions.

Large pendulum boxes (half-width 0.1, every second-order and cross term matters) at orders 2 and 4, with and
without the ball part, and boxes near the SEP followed long enough that the ball takes the errors over (its
radius grows from 0): every corner, centre and interior sample must lie in the set of every step
(`flow_reference`: the doubleton coordinates, or the ball around the box part).  The Lyapunov metric W is
checked by its defining property (the linearised flow contracts in `|W x|_2`), and `make_step` by what it builds.
On a quadratic field with a closed-form flow (`logistic`), single order-2 steps of sets with a large ball check the
ball's share of the cross terms and a carried ball of radius > 1 (`rho' = g rho`).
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


@pytest.mark.parametrize(("order", "ball", "pieces"), [(2, False, 1), (4, False, 1), (4, True, 1), (2, False, 2),
                                                      (4, True, 2), (4, True, 4)])
def test_second_order_step_encloses_reference_solutions(order, ball, pieces):
    """`pieces` > 1: the Hessian-radius term on nested sub-hulls (`hessian_radius_term`)."""
    system = pendulum()
    step = SecondOrderStep(TaylorTapes(system, order, second=True), metric=lyapunov_metric(system) if ball else None,
                           hessian_pieces=pieces)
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
    s2 = FlowSettings(order=3, apriori_iters=5, apriori_inflate=0.25, backend="numpy", hessian_pieces=4).resolve(system)
    step = make_step(system, s2)
    assert type(step) is SecondOrderStep and step.order == 3 and step.tapes.second and step.pieces == 4
    assert make_step(system, FlowSettings().resolve(system)).pieces == FlowSettings().hessian_pieces
    assert step.iters == 5 and step.inflate == 0.25 and step.tapes.backend == "numpy"
    assert np.array_equal(step.W, lyapunov_metric(system)) and np.allclose(step.Wi @ step.W, np.eye(2))
    s1 = FlowSettings(order=3, degree=1, apriori_iters=4, apriori_inflate=0.2).resolve(system)
    step = make_step(system, s1)
    assert type(step) is TaylorStep and step.order == 3 and not step.tapes.second
    assert step.iters == 4 and step.inflate == 0.2
    with pytest.raises(ValueError, match=r"^SecondOrderStep needs TaylorTapes\(\.\.\., second=True\)$"):
        SecondOrderStep(TaylorTapes(system, 3))
    assert SecondOrderStep(TaylorTapes(system, 3, second=True)).Wi is None


def _in_set(S, k, x, r0, slack=1e-12):
    """Is each point x `(p, n)` (with its initial-state offsets r0 `(p, n)`) in set k of S: the residual
    `x - xhat - C r0 - Q[r0, r0]/2` in `B [r] + W^-1 {|y| <= rho}` (bounded least squares, as `flow_reference`)."""
    from scipy.optimize import lsq_linear

    resid = x - S.xhat[k] - r0 @ S.C[k].T
    if S.Q is not None:
        resid -= 0.5 * np.einsum("ijl,pj,pl->pi", S.Q[k], r0, r0)
    rho = 0.0 if S.rho is None else float(S.rho[k])
    W = np.eye(S.n) if S.Wi is None else np.linalg.inv(S.Wi)
    bounds = (S.r_lo[k] - slack, S.r_hi[k] + slack)
    return np.array([np.linalg.norm(lsq_linear(W @ S.B[k], W @ d, bounds=bounds).fun) <= rho + slack for d in resid])


def test_one_step_of_a_set_with_every_part_large():
    """A set `xhat + C r0 + B r + W^-1 y` whose three parts are each 0.05-0.08 wide (the cross terms `H[C r0, B r]`,
    `H[B r, B r]` and the ball's image then matter): reference solutions from points of all three parts lie in the
    set after one second-order step, with and without the ball part."""
    from flow_reference import reference

    from certroa.certificates.flow import LohnerSet

    system = pendulum()
    W = lyapunov_metric(system)
    rng = np.random.default_rng(4)
    far = np.array([[1.0, 1.0], [2.0, -1.0], [-0.5, 0.8]])
    near = np.array([[0.2, 0.1], [-0.1, 0.2], [0.1, -0.2]])   # the ball contracts: the box part joins it
    for ball, centres, r_lo, r_hi, rho in ((False, far, -0.03, 0.03, 0.0), (True, far, -0.03, 0.03, 0.03),
                                           (True, near, 0.0, 0.02, 0.05)):
        step = SecondOrderStep(TaylorTapes(system, 4, second=True), metric=W if ball else None)
        S = LohnerSet.from_boxes(centres - 0.04, centres + 0.04)
        S.B = np.linalg.qr(rng.normal(size=(3, 2, 2)))[0]
        S.r_lo, S.r_hi = np.full((3, 2), r_lo), np.full((3, 2), r_hi)    # r not centred in the last case
        if ball:
            S.rho, S.Wi = np.full(3, rho), np.linalg.inv(W)
        X, h = S.hull(), np.full(3, 0.1)
        Y, ok = step.apriori(X, h)
        assert ok.all()
        new, _ = step.advance(S, X, Y, h)
        for k in range(3):
            r0 = rng.uniform(S.r0_lo[k], S.r0_hi[k], (40, 2))
            r0[:4] = [[S.r0_lo[k, 0], S.r0_lo[k, 1]], [S.r0_lo[k, 0], S.r0_hi[k, 1]],
                      [S.r0_hi[k, 0], S.r0_lo[k, 1]], [S.r0_hi[k, 0], S.r0_hi[k, 1]]]
            r = rng.choice([r_lo, r_hi], (40, 2))
            y = rng.normal(size=(40, 2))
            y *= rho / np.linalg.norm(y, axis=1, keepdims=True)
            x0 = S.xhat[k] + r0 @ S.C[k].T + r @ S.B[k].T + y @ np.linalg.inv(W).T
            x = reference(system, x0, 0.1)(0.1)
            assert np.all(_in_set(new, k, x, r0)), (ball, k)


def logistic():
    """`x1' = -x1 + x1^2, x2' = -2 x2`: a quadratic field (the second-order step's Hessian `h [H_f]` is exact, no
    hull remainder at order 2), SEP 0, saddle (1, 0); the flow in closed form (Bernoulli), `flow(x0, t)`."""
    system = generic(lambda x: ca.vertcat(-x[0] + x[0] ** 2, -2.0 * x[1]), 2, name="logistic")

    def flow(x0, t):
        e = np.exp(-t)
        return np.stack([x0[:, 0] * e / (1.0 - x0[:, 0] * (1.0 - e)), x0[:, 1] * e * e], axis=1)

    return system, flow


def _step_and_check(xhat, half, r_half, rho, h, rng):
    """One order-2 step of the set `xhat + C r0 + B r + W^-1 y` (C = B = I, |r0| <= half, |r| <= r_half,
    `|y|_2 <= rho`, W the Lyapunov metric) of `logistic`: returns the new set and, per initial point (corners and
    random points of r0, corners of r, the ball's rim along its axes and at random), whether its exact image lies
    in it."""
    from certroa.certificates.flow import LohnerSet

    system, flow = logistic()
    W = lyapunov_metric(system)
    step = SecondOrderStep(TaylorTapes(system, 2, second=True), metric=W)
    S = LohnerSet.from_boxes(xhat[None] - half, xhat[None] + half)
    S.r_hi = np.broadcast_to(np.asarray(r_half, float), (1, 2)).copy()
    S.r_lo = -S.r_hi
    S.rho, S.Wi = np.full(1, rho), np.linalg.inv(W)
    X, hh = S.hull(), np.full(1, h)
    Y, ok = step.apriori(X, hh)
    assert ok.all()
    new, _ = step.advance(S, X, Y, hh)
    assert np.all(new.r_lo <= new.r_hi) and np.all(new.rho >= 0)
    corners = np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]], float)
    r0 = np.vstack([corners, rng.uniform(-1, 1, (4, 2))]) * half
    u = rng.normal(size=(4, 2))
    y = np.vstack([corners[:, :1] * [1, 0], corners[:, 1:] * [0, 1], u / np.linalg.norm(u, axis=1, keepdims=True)])
    y = np.unique(y, axis=0) * rho
    i, j, k = (a.ravel() for a in np.meshgrid(np.arange(len(r0)), np.arange(4), np.arange(len(y)), indexing="ij"))
    r0, r, y = r0[i], corners[j] * r_half, y[k]
    x0 = xhat + r0 + r + y @ S.Wi.T
    return new, _in_set(new, 0, flow(x0, h), r0)


def test_the_balls_box_enters_the_cross_terms():
    """A ball of radius 0.2 beside a box part of 0.3 and `C r0` of 0.2 on the quadratic field: the cross term
    `h H_f[C r0, B r + W^-1 y]` (0.05 * 2 * 0.2 * 0.5) is attained at the corners with y on the ball's x1 axis and
    nothing else covers it (no hull remainder at order 2; the Taylor remainder is O(h^2)), so dropping the ball's
    box from `|q + B r + W^-1 y|` leaves exact images outside."""
    new, inside = _step_and_check(np.zeros(2), 0.2, 0.3, 0.2, 0.05, np.random.default_rng(5))
    assert inside.all() and inside.size == 256
    assert new.rho[0] > 0.2 * 0.95                                 # contracting (g = 0.95): e went into the ball


def test_a_carried_ball_wider_than_one():
    """At the saddle (1, 0) the step expands (`g = 1 + h` in the Lyapunov norm) while the box part (along the
    contracting x2 only) does not, so the ball of radius 1.5 is only carried, `rho' = g rho`: the exact images of
    its rim lie in the new set (a radius > 1 tells `g rho` from, e.g., `g / rho`)."""
    new, inside = _step_and_check(np.array([1.0, 0.0]), 0.1, np.array([0.0, 0.01]), 1.5, 0.05,
                                  np.random.default_rng(6))
    assert inside.all() and inside.size == 256
    assert np.isclose(new.rho[0], 1.05 * 1.5, rtol=1e-12) and np.all(new.r_hi > 0.01)  # carried; e in the box


def test_logistic_flow_is_the_reference():
    from flow_reference import reference

    system, flow = logistic()
    x0 = np.array([[2.6, -1.0], [-1.4, 0.5], [0.3, 0.2]])
    assert np.allclose(reference(system, x0, 0.05)(0.05), flow(x0, 0.05), rtol=1e-11, atol=1e-13)
