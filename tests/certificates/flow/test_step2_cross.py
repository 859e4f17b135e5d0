"""The structured cross / quadratic bounds of the second-order step (`SecondOrderStep.cross_terms`).

`cross_terms` bounds `E^T Hs_i C r0` and `|E^T Hs_i E|` over `E = e1 + W^-1 y` (`|e1| <= b1`, `|y|_2 <= rho`,
`|r0| <= a0`).  In one dimension every bound is attained (at `e1 = b1`, `y = rho`, `r0 = a0`), so each piece of
the formula (the box part, the ball's cross part, the ring `2 e1 H W^-1 y`, the ball's square) is checked to be
present and exact; in three dimensions, with a nonsymmetric Hessian midpoint, random and extreme samples stay below
the bounds.  On Case III (n = 6) a slice box whose old enclosure blew up after 30-40 s now enters K, and
high-precision reference solutions from its corners and interior lie in every traced set.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from certroa.certificates.flow.step2 import SecondOrderStep


def bounds(H, C, a0, b1, rho, W):
    st = SimpleNamespace(W=W, Wi=None if W is None else np.linalg.inv(W))
    return SecondOrderStep.cross_terms(st, H, C, a0, b1, rho)


@pytest.mark.parametrize(("b1", "rho"), [(0.3, 0.0), (0.0, 0.2), (0.3, 0.2)])
def test_one_dimensional_bounds_are_attained(b1, rho):
    """n = 1, W = 1: cross = h c a0 (b1 + rho) and quad = h (b1 + rho)^2, attained: dropping any piece (the ball
    in the cross term, the ring, the ball's square) or doubling one moves the bound off the exact value."""
    h, c, a0 = 0.7, -1.3, 0.05
    H = np.full((1, 1, 1, 1), h)
    cross, quad = bounds(H, np.full((1, 1, 1), c), np.array([[a0]]), np.array([[b1]]), np.array([rho]),
                         np.eye(1))
    exact_cross = abs(h * c * a0) * (b1 + rho)     # E^T H C r0 at e1 = b1, y = rho, r0 = a0 (sign of h c)
    exact_quad = h * (b1 + rho) ** 2
    assert exact_cross <= cross[0, 0] <= exact_cross * (1 + 1e-12) + 1e-300
    assert exact_quad <= quad[0, 0] <= exact_quad * (1 + 1e-12) + 1e-300


def test_without_a_metric_only_the_box_part_counts():
    H = np.full((1, 1, 1, 1), 2.0)
    cross, quad = bounds(H, np.ones((1, 1, 1)), np.array([[0.1]]), np.array([[0.2]]), np.array([5.0]), None)
    assert np.isclose(cross[0, 0], 2.0 * 0.1 * 0.2, rtol=1e-12) and np.isclose(quad[0, 0], 2.0 * 0.04, rtol=1e-12)


def test_three_dimensional_samples_stay_below_the_bounds():
    rng = np.random.default_rng(3)
    m, n = 4, 3
    H = rng.normal(size=(m, n, n, n))                  # midpoints need not be symmetric: Hs = (H + H^T) / 2
    C = rng.normal(size=(m, n, n))
    a0, b1, rho = rng.uniform(0.01, 0.1, (m, n)), rng.uniform(0.0, 0.05, (m, n)), rng.uniform(0.0, 0.05, m)
    W = rng.normal(size=(n, n)) + 3 * np.eye(n)
    W /= np.linalg.norm(W, 2)
    Wi = np.linalg.inv(W)
    cross, quad = bounds(H, C, a0, b1, rho, W)
    Hs = 0.5 * (H + np.swapaxes(H, -1, -2))
    worst_c, worst_q = np.zeros((m, n)), np.zeros((m, n))
    for _ in range(4000):
        r0 = a0 * rng.choice([-1.0, 1.0], (m, n)) * rng.uniform(0.5, 1.0, (m, 1))
        e1 = b1 * rng.choice([-1.0, 1.0], (m, n))
        y = rng.normal(size=(m, n))
        y *= (rho / np.linalg.norm(y, axis=1))[:, None]
        E = e1 + y @ Wi.T
        Cr = np.einsum("mjk,mk->mj", C, r0)
        worst_c = np.maximum(worst_c, np.abs(np.einsum("mj,mijl,ml->mi", E, Hs, Cr)))
        worst_q = np.maximum(worst_q, np.abs(np.einsum("mj,mijl,ml->mi", E, Hs, E)))
    assert np.all(worst_c <= cross) and np.all(worst_q <= quad)
    assert np.all(worst_c > 0.2 * cross)               # the bounds are not vacuous


@pytest.mark.slow
def test_case3_slice_box_enters_and_encloses_reference_solutions():
    """A Case III slice cell (edge 0.025, off-plane half-width 1e-3) whose enclosure grew to 0.047 by t = 33 with the
    plain bounds (and past the width limit at 42 s): with the structured ones it stays below 0.03, and reference
    solutions from its corners and interior lie in every traced set."""
    from flow_reference import check_trace, sample_points

    import certroa
    from certroa.certificates.flow import FlowSettings, TargetSet, integrate
    from certroa.certificates.flow.step2 import make_step

    system = certroa.load_case("case3")
    s = FlowSettings.from_system(system).resolve(system)
    lo = np.full((1, 6), -1e-3)
    hi = -lo
    lo[0, :2], hi[0, :2] = [-0.3805, 0.7875], [-0.3555, 0.8125]
    out = integrate(make_step(system, s), TargetSet([]), lo, hi, s.replace(t_max=33.0), trace=True)
    pts, owner = sample_points(lo, hi, 24, np.random.default_rng(0))
    assert check_trace(system, lo, hi, out, pts, owner)["end_checks"] > 3000
    last = out.trace[-1]
    assert np.max(last["hull_hi"] - last["hull_lo"]) < 0.03          # 0.047 with the plain bounds


def test_second_order_terms_take_the_smaller_of_the_two_bounds():
    """The step uses `min(plain, structured)` for the cross and the quadratic term, each on its own."""
    st = SimpleNamespace()
    n = 2
    H = np.full((1, n, n, n), 0.5)
    Cb, b, zero = np.full((1, n), 0.1), np.full((1, n), 0.2), np.zeros((1, n))
    plain_cross, plain_quad = 4 * 0.5 * 0.1 * 0.2, 4 * 0.5 * 0.2 * 0.2      # form_up over n^2 = 4 equal terms
    f = SecondOrderStep.second_order_terms
    base = f(st, H, np.zeros_like(H), Cb, b, zero)
    assert np.allclose(base, plain_cross + 0.5 * plain_quad, rtol=1e-12)
    small = (np.full((1, n), 1e-3), np.full((1, n), 2e-3))
    assert np.allclose(f(st, H, np.zeros_like(H), Cb, b, zero, small), 1e-3 + 1e-3, rtol=1e-12)
    mixed = (np.full((1, n), 1e-3), np.full((1, n), 1.0))                      # quad: the plain bound is smaller
    assert np.allclose(f(st, H, np.zeros_like(H), Cb, b, zero, mixed), 1e-3 + 0.5 * plain_quad, rtol=1e-12)
