"""Reference checks: high-precision solutions from corners, centres and random interior points of boxes lie inside
the validated enclosures at every step end, and inside the a-priori boxes at times inside the steps.

Systems: the three paper cases (boxes near the SEP that enter the SEP ellipsoid, boxes far out whose enclosure
outgrows the width limit), a damped pendulum (boxes whose flow passes near the saddle at (pi, 0)) and a reversed
Van der Pol oscillator (boxes outside the unstable limit cycle that leave the window, with finite-time escape).
"""

import casadi as ca
import numpy as np
import pytest
from flow_reference import check_trace, sample_points

import certroa
from certroa.certificates import sep_neighbourhood
from certroa.certificates.flow import (
    REASONS,
    FlowSettings,
    SecondOrderStep,
    TargetSet,
    TaylorStep,
    TaylorTapes,
    integrate,
    make_step,
    targets_of,
)
from certroa.certificates.flow.targets import EllipsoidTarget
from certroa.systems import generic


def pendulum():
    return generic(lambda x: ca.vertcat(x[1], -ca.sin(x[0]) - 0.5 * x[1]), 2, name="pendulum")


def reversed_vdp(mu=1.0):
    return generic(lambda x: ca.vertcat(-x[1], x[0] + mu * (x[0] ** 2 - 1.0) * x[1]), 2, name="reversed_vdp")


def run(system, centres, half, settings, seed=0, k_random=20):
    K = sep_neighbourhood(system)
    settings = settings.resolve(system)
    step = make_step(system, settings)
    lo, hi = centres - half, centres + half
    out = integrate(step, TargetSet(targets_of(K, system)), lo, hi, settings, trace=True)
    pts, owner = sample_points(lo, hi, k_random, np.random.default_rng(seed))
    counts = check_trace(system, lo, hi, out, pts, owner)
    return out, counts


@pytest.mark.parametrize("degree", [2, pytest.param(1, marks=pytest.mark.slow)])   # 2: the default step
@pytest.mark.parametrize("name", ["case1", "case2", "case3"])
def test_paper_cases(name, degree):
    system = certroa.load_case(name)
    n = system.n
    rng = np.random.default_rng(1)
    near = rng.uniform(-0.02, 0.02, (2, n))
    far = rng.uniform(-0.6, 0.6, (2, n))
    # a few seconds of flow in 4-D / 6-D (each step replays thousands of interval instructions); longer below
    settings = FlowSettings(t_max=1.5 if n > 2 else 20.0, width_limit=0.2, degree=degree)
    out, counts = run(system, np.vstack([near, far]), 0.002, settings, k_random=10)
    assert counts["end_checks"] > 300 and counts["inside_checks"] > 300
    assert set(REASONS[r] for r in out.reason) <= {"entered", "width", "time"}


def test_pendulum_near_saddle():
    system = pendulum()
    # the stable manifold of the saddle (pi, 0) crosses x1 = -2 at x2 = 3.68296 (bisection by simulation): starts
    # 0.01 and 0.03 below it pass within 0.1 - 0.2 of the saddle, the one above it slips over it
    centres = np.array([[-2.0, 3.6730], [-2.0, 3.6530], [-2.0, 3.6930]])
    out, counts = run(system, centres, 0.002, FlowSettings(t_max=12.0, width_limit=2.0, domain=8.0))
    assert counts["end_checks"] > 1000
    reached = max(float(np.max(rec["hull_hi"][:, 0])) for rec in out.trace)
    assert reached > 2.9  # the enclosures did pass near the saddle


def test_reversed_vdp_leaves_window_and_escapes():
    system = reversed_vdp()
    centres = np.array([[2.2, 0.0], [0.0, 2.3], [0.5, 0.5]])
    out, counts = run(system, centres, 0.01, FlowSettings(t_max=20.0, domain=6.0))
    reasons = [REASONS[r] for r in out.reason]
    assert reasons[0] in ("domain", "stalled", "width") and reasons[1] in ("domain", "stalled", "width")
    assert reasons[2] == "entered"
    assert counts["inside_checks"] > 100


@pytest.mark.slow
@pytest.mark.parametrize("name", ["case2", "case3"])
def test_paper_cases_long(name):
    """Ten seconds of flow from boxes spread over the window (well under a minute each)."""
    system = certroa.load_case(name)
    centres = np.random.default_rng(2).uniform(-0.5, 0.5, (6, system.n))
    out, counts = run(system, centres, 0.003, FlowSettings(t_max=10.0, width_limit=0.3), k_random=30)
    assert counts["end_checks"] > 5000


def test_order_one_for_lipschitz_field():
    """A field with fabs is integrated at order 1 (interval Euler, no derivatives) and refused above."""
    system = generic(lambda x: ca.vertcat(-x[0] + 0.3 * ca.fabs(x[1]), -x[1] - 0.2 * ca.fabs(x[0])), 2,
                     name="kinked")
    with pytest.raises(certroa.errors.ModelError, match="order=1"):
        TaylorTapes(system, 3)
    # V = |x|^2: Vdot = -2|x|^2 + 0.6 x1|x2| - 0.4 x2|x1| <= -|x|^2, so every ball around 0 is in the ROA
    # (proven by hand above, not by a certroa prover: the entry test is used directly, without the trust check)
    K = TargetSet([EllipsoidTarget(np.eye(2), 0.2**2, name="ball")])
    # order 1 has no linear part (S = I): the enclosure translates but never contracts, so only boxes that the
    # flow carries into K before their enclosure outgrows it are proven
    settings = FlowSettings(order=1, h0=0.01, h_max=0.02, t_max=2.0).resolve(system)
    lo, hi = np.array([[0.17, 0.05], [0.5, -0.3]]), np.array([[0.19, 0.07], [0.52, -0.28]])
    out = integrate(TaylorStep(TaylorTapes(system, 1)), K, lo, hi, settings,
                    trace=True)
    pts, owner = sample_points(lo, hi, 20, np.random.default_rng(0))
    assert check_trace(system, lo, hi, out, pts, owner)["end_checks"] > 100
    assert out.proven[0] and not out.proven[1]


def test_reference_catches_dropped_second_order_terms():
    """Mutation at enclosure level: the second-order step without its cross / Hessian-remainder terms loses
    reference solutions of the pendulum within one step; the correct step keeps every one."""

    class NoSecondOrderTerms(SecondOrderStep):
        def second_order_terms(self, Hc, Hr, Cb, b, dlt, cross=None, Hsub=()):
            return np.zeros_like(Cb)

    system = pendulum()
    centres = np.array([[-2.0, 3.6730], [1.0, 1.0], [2.0, -1.0]])
    lo, hi = centres - 0.1, centres + 0.1
    s = FlowSettings(t_max=3.0, width_limit=5.0, domain=8.0).resolve(system)
    pts, owner = sample_points(lo, hi, 30, np.random.default_rng(0))
    tapes = TaylorTapes(system, 4, second=True)
    good = integrate(SecondOrderStep(tapes), TargetSet([]), lo, hi, s, trace=True)
    assert check_trace(system, lo, hi, good, pts, owner)["end_checks"] > 1000
    bad = integrate(NoSecondOrderTerms(tapes), TargetSet([]), lo, hi, s, trace=True)
    with pytest.raises(AssertionError, match="reference outside"):
        check_trace(system, lo, hi, bad, pts, owner)
