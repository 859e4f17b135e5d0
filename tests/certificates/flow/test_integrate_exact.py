"""The stepping loop (`integrate.py`) against the exact flow of a linear system `x' = A x`, `phi(t) = expm(A t)`.

A box's image under a linear map is the convex hull of its corners' images, so the exact hull of `phi(t, B)` and
the largest `|x|^2` over it are attained at corners: every recorded step (`trace=True`) is checked against them,
with the float reference's own error (`expm`, < 1e-14 here) taken against the test, not for it.  Checked: each
step's set at `t0 + h` holds the exact image, each a-priori box holds the exact images over `[t0, t0 + h]`
(sampled times), a proven box's exact image at its entry time `t` (the sum of its steps) lies in the target, the
outcome's counters, hulls and edge stretches equal what the trace and the exact flow say, every stop reason
happens as documented, and a halved step equals a step started at that size (one a-priori enclosure per step)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import expm

from certroa.certificates.flow import FlowSettings, TargetSet, TaylorStep, TaylorTapes, integrate
from certroa.certificates.flow.integrate import DOMAIN, ENTERED, REASONS, STALLED, STEPS, TIME, WIDTH
from certroa.certificates.flow.targets import BoxTarget, EllipsoidTarget
from certroa.errors import ConfigError
from certroa.systems import generic
from certroa.systems.interval import Interval

A = np.array([[-1.0, 3.0], [-0.5, -1.5]])     # a non-normal stable focus: rows and columns of expm differ
ERR = 1e-12                                   # taken against the test: far above expm's error, far below slack
C_K = 0.04                                    # K = {|x|^2 <= 0.04}


@pytest.fixture(scope="module")
def system():
    return generic(lambda x: ca.vertcat(A[0, 0] * x[0] + A[0, 1] * x[1], A[1, 0] * x[0] + A[1, 1] * x[1]), 2,
                   name="linear")


@pytest.fixture(scope="module")
def step(system):
    return TaylorStep(TaylorTapes(system, 4))


def settings(**kw):
    base = dict(t_max=8.0, width_limit=1.0, domain=5.0, window=1.0, h0=0.05, h_max=0.3)
    return FlowSettings(**{**base, **kw})


def corners(lo, hi):
    bits = np.array([[0, 0], [0, 1], [1, 0], [1, 1]], bool)
    return np.where(bits, hi, lo)                          # (4, 2)


def image(lo, hi, t):
    """`(4, 2)` exact images of the corners at time t, or `(len(t), 4, 2)` for an array of times."""
    E = expm(A * np.asarray(t, float)[..., None, None])   # batched
    return np.einsum("...ij,cj->...ci", E, corners(lo, hi))


LO = np.array([[0.5, 0.3], [-0.6, 0.4], [0.05, -0.05], [0.7, -0.5], [-0.3, -0.7]])
HI = LO + np.array([[0.02, 0.01], [0.01, 0.03], [0.02, 0.02], [0.03, 0.02], [0.02, 0.02]])


@pytest.fixture  # per test: mutmut selects the tests that call integrate themselves, a cached result hides it
def run(step):
    K = EllipsoidTarget(np.eye(2), C_K)
    never = BoxTarget(np.array([[3.0, 3.0]]), np.array([[3.1, 3.1]]), name="never")
    return integrate(step, TargetSet([never, K]), LO, HI, settings(), trace=True)


def test_every_step_encloses_the_exact_flow(run):
    assert len(run.trace) > 5
    for rec in run.trace:
        assert set(rec) == {"idx", "t0", "h", "Y_lo", "Y_hi", "set", "hull_lo", "hull_hi"}
        assert np.array_equal(rec["set"].hull().lo, rec["hull_lo"])
        for j, k in enumerate(rec["idx"]):
            t0, h = rec["t0"][j], rec["h"][j]
            assert h > 0 and t0 >= 0
            X = image(LO[k], HI[k], t0 + h)
            assert np.all(rec["hull_lo"][j] <= X.min(0) - ERR) and np.all(X.max(0) + ERR <= rec["hull_hi"][j])
            s = np.linspace(t0, t0 + h, 5)
            Xs, e = image(LO[k], HI[k], s), np.where(s > 0, ERR, 0.0)[:, None]   # expm(0) = I exactly
            assert np.all(rec["Y_lo"][j] <= Xs.min(1) - e) and np.all(Xs.max(1) + e <= rec["Y_hi"][j])


def test_proven_boxes_enter_the_target_at_their_own_time(run):
    """Boxes 0, 1, 3, 4 start outside K and enter it; box 2 starts inside (t = 0, no step).  Each proven box's
    time is the sum of its own steps, its outcome hull is its last step's, and at that time its exact image lies
    in K (target index 1: the first target never holds anything)."""
    assert list(run.reason) == [ENTERED] * 5 and list(run.target) == [1] * 5
    assert run.t[2] == 0.0 and run.steps[2] == 0
    for k in range(5):
        X0 = corners(LO[k], HI[k])
        assert (np.sum(X0 ** 2, axis=1).max() <= C_K) == (k == 2)
        hs = [rec["h"][list(rec["idx"]).index(k)] for rec in run.trace if k in rec["idx"]]
        t = 0.0
        for h in hs:
            t += h
        assert run.steps[k] == len(hs) and run.t[k] == t
        assert np.sum(image(LO[k], HI[k], t) ** 2, axis=1).max() + ERR <= C_K
        if hs:
            last = [rec for rec in run.trace if k in rec["idx"]][-1]
            j = list(last["idx"]).index(k)
            assert np.array_equal(run.hull_lo[k], last["hull_lo"][j])
            assert np.array_equal(run.hull_hi[k], last["hull_hi"][j])
            # one step earlier the set was not yet inside K (entry is tested after every step)
            assert run.steps[k] >= 1
        else:                                           # the initial set's hull: the box, outward rounded
            assert np.all(run.hull_lo[k] <= LO[k]) and np.all(HI[k] <= run.hull_hi[k])
            assert np.allclose(run.hull_lo[k], LO[k], rtol=0, atol=1e-15)
            assert np.allclose(run.hull_hi[k], HI[k], rtol=0, atol=1e-15)
    assert np.array_equal(run.width, np.max(run.hull_hi - run.hull_lo, axis=1))
    assert run.counts() == {"entered": 5, "width": 0, "domain": 0, "stalled": 0, "steps": 0, "time": 0}
    assert list(run.proven) == [True] * 5


def test_stretch_is_the_image_of_each_edge(run):
    """`stretch[k, j] = |C e_j|_2 (hi - lo)_j`, C the set's linear part: for a linear field C = expm(A t) up to
    the Taylor error (relative 1e-3 here; rows and columns of expm differ by far more)."""
    for k in range(5):
        ref = np.linalg.norm(expm(A * run.t[k]), axis=0) * (HI[k] - LO[k])
        assert np.allclose(run.stretch[k], ref, rtol=1e-3, atol=0)


def test_each_stop_reason_as_documented(step):
    """Width, domain, steps and time limits and a stalled a-priori enclosure, one box each, none proven."""
    K = TargetSet([EllipsoidTarget(np.eye(2), 1e-4)])
    lo, hi = np.array([[0.5, 0.5]]), np.array([[0.52, 0.51]])
    wide = integrate(step, K, lo - 0.3, hi, settings(width_limit=0.3))       # an edge of 0.32 > 0.3 at t = 0
    assert wide.reason[0] == WIDTH and wide.steps[0] == 0 and wide.width[0] == pytest.approx(0.32)
    ok = integrate(step, K, lo - 0.25, hi, settings(width_limit=0.3, t_max=0.02))
    assert ok.reason[0] == TIME and ok.steps[0] >= 1
    far = integrate(step, K, lo, hi, settings(domain=0.53, t_max=0.02))
    assert far.reason[0] == TIME and far.steps[0] >= 1
    out = integrate(step, K, lo, hi, settings(domain=0.519))
    assert out.reason[0] == DOMAIN and out.steps[0] == 0
    neg = integrate(step, K, -hi, -lo, settings(domain=0.519))               # lo = -0.52 < -0.519
    assert neg.reason[0] == DOMAIN and neg.steps[0] == 0
    two = integrate(step, K, np.vstack([lo, lo - 0.1]), np.vstack([hi, hi - 0.1]), settings(domain=0.519, t_max=0.02))
    assert list(two.reason) == [DOMAIN, TIME] and list(two.steps > 0) == [False, True]   # per box, not per batch
    few = integrate(step, K, lo, hi, settings(max_steps=3))
    assert few.reason[0] == STEPS and few.steps[0] == 3
    short = integrate(step, K, lo, hi, settings(t_max=0.12, h0=0.05))
    assert short.reason[0] == TIME and short.t[0] == pytest.approx(0.12, abs=1e-15) and short.steps[0] >= 2
    # h0 = 2 fails the Picard test (|A| h > 1), 1 fails, and a halving below h_min = 0.6 stops the box
    stalled = integrate(step, K, lo, hi, settings(h0=2.0, h_max=2.0, h_min=0.6))
    assert stalled.reason[0] == STALLED and stalled.steps[0] == 0 and stalled.t[0] == 0.0
    assert set(REASONS[1:]) == set(stalled.counts())


def test_a_halved_step_is_the_step_started_at_that_size(step):
    """h0 = 2 fails the a-priori test and is halved until it passes; the step then taken is exactly the step a run
    started at that size takes (its a-priori box and set), and the enclosures still hold the exact flow."""
    lo, hi = np.array([[0.5, 0.3], [0.2, 0.2]]), np.array([[0.52, 0.31], [0.22, 0.21]])
    K = TargetSet([EllipsoidTarget(np.eye(2), 1e-4)])
    big = integrate(step, K, lo, hi, settings(h0=2.0, h_max=2.0, max_steps=1), trace=True)
    h = big.trace[0]["h"]
    assert np.all(h < 2.0) and np.all(h >= 0.05) and np.all(big.steps == 1)
    for k in range(2):
        one = integrate(step, K, lo[[k]], hi[[k]], settings(h0=h[k], h_max=2.0, max_steps=1), trace=True)
        for key in ("Y_lo", "Y_hi", "hull_lo", "hull_hi"):
            assert np.array_equal(one.trace[0][key][0], big.trace[0][key][k])
        X = image(lo[k], hi[k], h[k])
        assert np.all(big.hull_lo[k] <= X.min(0) - ERR) and np.all(X.max(0) + ERR <= big.hull_hi[k])


def test_step_sizes_follow_the_documented_rule(step):
    """After an accepted step of order p the next is `h clip(0.9 (tol / rho)^(1/p), 0.3, 2)`, at most h_max and
    cut to the time left; rho is the largest radius of that step's remainder `step.remainder(Y, h)`."""
    s = settings(t_max=3.0, h0=0.01, h_max=0.25)
    K = TargetSet([EllipsoidTarget(np.eye(2), 1e-6)])
    out = integrate(step, K, LO[:2], HI[:2], s, trace=True)
    seen = 0
    for a, b in zip(out.trace[:-1], out.trace[1:], strict=False):
        for j, k in enumerate(a["idx"]):
            if k not in b["idx"]:
                continue
            i = list(b["idx"]).index(k)
            h = a["h"][[j]]
            z = step.remainder(Interval(a["Y_lo"][[j]], a["Y_hi"][[j]]), h)
            rho = np.max(0.5 * (z.hi - z.lo))
            tol = s.rel_tol * np.max(a["hull_hi"][j] - a["hull_lo"][j]) + s.abs_tol
            nxt = min(h[0] * np.clip(0.9 * (tol / rho) ** (1.0 / step.order), 0.3, 2.0), s.h_max)
            nxt = min(nxt, max(s.t_max - b["t0"][i], s.h_min))
            assert b["h"][i] == pytest.approx(nxt, rel=1e-12)
            seen += 1
    assert seen > 10


def test_a_box_inside_the_first_target_is_proven_at_time_zero(step, system):
    """Target index 0 counts at t = 0 as at any step; the outcome's arrays are integer indices and counters, and
    the trace is recorded only when asked."""
    K = TargetSet([EllipsoidTarget(np.eye(2), C_K)])
    out = integrate(step, K, LO[2:4], HI[2:4], settings())
    assert list(out.reason) == [ENTERED, ENTERED] and list(out.target) == [0, 0] and out.trace == []
    assert out.t[0] == 0.0 and out.steps[0] == 0 and out.steps[1] > 0
    assert out.reason.dtype == np.int64 and out.steps.dtype == np.int64 and out.target.dtype == np.int64
    with pytest.raises(ConfigError, match=r"^integrate needs concrete t_max, width_limit and domain: pass "
                                          r"settings\.resolve\(system\)$"):
        integrate(step, K, LO, HI, FlowSettings())


def test_order_one_keeps_its_step(system):
    """Order 1: the remainder `h f(Y)` is the whole motion, so h stays h0 (cut only at t_max); the sets still hold
    the exact flow."""
    one = TaylorStep(TaylorTapes(system, 1))
    out = integrate(one, TargetSet([EllipsoidTarget(np.eye(2), 1e-6)]), LO[:1], HI[:1],
                    settings(order=1, t_max=0.105, h0=0.01, h_max=0.3), trace=True)
    hs = [rec["h"][0] for rec in out.trace]
    assert len(hs) >= 10 and all(h == 0.01 for h in hs[:-1]) and out.reason[0] == TIME
    for rec in out.trace:
        X = image(LO[0], HI[0], rec["t0"][0] + rec["h"][0])
        assert np.all(rec["hull_lo"][0] <= X.min(0) - ERR) and np.all(X.max(0) + ERR <= rec["hull_hi"][0])
