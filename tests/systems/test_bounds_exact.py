"""`systems.bounds` against exact references (issue #20, mutation survivors of bounds.py): fields whose suprema are
known in closed form (`f = -x`, a quadratic field with a constant Hessian), matrices whose spectral norm is an
integer or is computed to 50 digits, and inputs where the float norm has no slack (a norm attained by the
Frobenius branch, entries whose squares underflow, non-finite members of a stack)."""

from fractions import Fraction

import mpmath
import numpy as np
import pytest

from certroa.systems.bounds import ball_boxes, bounds_ball, f_norm, hess_norm, jac_norm, spectral_upper
from certroa.systems.generic import from_equations


@pytest.fixture(scope="module")
def linear():
    return from_equations(["-x1", "-x2"], name="linear2")


@pytest.fixture(scope="module")
def quadratic():
    # D2f is constant: H_1 = [[0, 3], [3, 0]], H_2 = [[4, 0], [0, 0]]; the bound's formula sqrt(3^2 + 4^2) = 5
    return from_equations(["-x1 + 3*x1*x2", "-x2 + 2*x1**2"], name="quadratic2")


def _exact_norm2(A: np.ndarray) -> mpmath.mpf:
    """Spectral norm of a float matrix to 50 digits (the largest singular value of the exact matrix)."""
    with mpmath.workdps(50):
        return max(mpmath.svd_r(mpmath.matrix(A.tolist()), compute_uv=False))


def test_spectral_upper_holds_where_the_norm_is_an_integer():
    """1x1, rank one (u v^T, |u| = 5, |v| = 3: the Frobenius branch is the smaller one) and the identity (the SVD
    branch): the bound is >= the exact norm and within 1e-11 of it."""
    A = np.zeros((3, 2, 3))
    A[0, 0, 0] = 3.0
    A[1] = np.outer([3.0, 4.0], [1.0, 2.0, 2.0])
    A[2, :2, :2] = np.eye(2)
    b = spectral_upper(A)
    for bk, exact in zip(b, (3.0, 15.0, 1.0), strict=True):
        assert exact <= bk <= exact * (1 + 1e-11)


def test_spectral_upper_holds_against_50_digit_references():
    rng = np.random.default_rng(7)
    A = np.abs(rng.normal(size=(12, 4, 3))) * 10.0 ** rng.integers(-3, 4, (12, 1, 1))
    A[::3] = np.abs(rng.normal(size=(4, 1))) @ np.abs(rng.normal(size=(1, 3)))[None]  # rank one: Frobenius branch
    b = spectral_upper(A)
    for k in range(A.shape[0]):
        exact = _exact_norm2(A[k])
        assert exact <= b[k] <= exact * (1 + 1e-11)


def test_spectral_upper_of_tiny_entries_covers_the_underflowed_squares():
    """Entries 1e-163: their squares underflow to 0, so the Frobenius branch is 0 and only the absolute underflow
    allowance sqrt(k) 2^-510 remains; it must still cover the exact norm 2e-163."""
    A = np.full((1, 2, 2), 1e-163)
    b = spectral_upper(A)
    assert b[0] > 0 and Fraction(b[0]) ** 2 >= 4 * Fraction(1e-163) ** 2
    assert b[0] <= 2.0 * 2.0**-510 * (1 + 1e-12)


def test_spectral_upper_is_inf_exactly_for_the_non_finite_members():
    A = np.ones((4, 2, 2))
    A[1, 0, 1], A[3, 1, 1] = np.nan, np.inf
    b = spectral_upper(A)
    assert b[1] == np.inf and b[3] == np.inf
    assert 2.0 <= b[0] <= 2.0 * (1 + 1e-11) and b[2] == b[0]
    assert np.all(spectral_upper(np.full((2, 2, 2), np.nan)) == np.inf)


def test_f_norm_of_minus_x_is_the_exact_farthest_corner(linear):
    """`f = -x` is enclosed exactly, so `sup ||f||` over a box is the norm of its farthest corner: compared with
    exact rationals (bound^2 >= sum of squares) per box of a batch, and within 1e-14 of it."""
    rng = np.random.default_rng(5)
    lo = rng.uniform(-2, 2, (30, 2))
    hi = lo + rng.uniform(0, 1, (30, 2))
    lo[0], hi[0] = [3.0, 4.0], [3.0, 4.0]  # a point box: the norm is 5 exactly
    b = f_norm(linear, lo, hi)
    for k in range(lo.shape[0]):
        far = np.maximum(np.abs(lo[k]), np.abs(hi[k]))
        exact2 = sum(Fraction(v) ** 2 for v in far)
        assert b[k] > 0 and Fraction(b[k]) ** 2 >= exact2
        assert b[k] <= float(np.sqrt(float(exact2))) * (1 + 1e-14)
    assert 5.0 <= b[0] <= 5.0 * (1 + 1e-14)


def test_norms_of_tiny_values_keep_the_underflow_allowance():
    """|x| ~ 1e-160: the squares are subnormal or 0, so the bounds rest on the absolute allowance sqrt(k) 2^-510
    (added, never subtracted)."""
    s = from_equations(["-x1 + 1e-160*x1*x2", "-x2"], name="tiny")
    P = np.array([[1e-160, -3e-160]])
    fb, hb = f_norm(s, P, P)[0], hess_norm(s, P, P)[0]
    assert fb > 0 and Fraction(fb) ** 2 >= Fraction(1e-160) ** 2 * (1 + 9) * (1 - Fraction(1, 10**6))
    assert fb <= np.sqrt(2) * 2.0**-510 * (1 + 1e-12) + 1e-159
    assert hb > 0 and Fraction(hb) >= Fraction(1e-160)          # ||H_1|| = 1e-160 (off-diagonal pair)
    assert hb <= 8.0 * 2.0**-510


def test_f_norm_and_jac_norm_of_an_overflowing_field_are_inf_not_nan():
    s = from_equations(["-x1 + 1e-300*(exp(800*x1) - 0.5*exp(800*x1))", "-x2"], name="overflow")
    lo, hi = np.array([[0.0, 0.0], [-0.1, -0.1]]), np.array([[1.0, 1.0], [0.1, 0.1]])
    fb, jb = f_norm(s, lo, hi), jac_norm(s, lo, hi)
    assert fb[0] == np.inf and jb[0] == np.inf
    assert np.isfinite(fb[1]) and np.isfinite(jb[1])


def test_jac_norm_of_minus_x_is_one(linear):
    b = jac_norm(linear, np.array([[-1.0, 2.0]]), np.array([[0.5, 3.0]]))
    assert 1.0 <= b[0] <= 1.0 + 1e-11


def test_hess_norm_of_a_constant_hessian_is_the_formula(quadratic):
    """Constant H_1 = [[0, 3], [3, 0]], H_2 = [[4, 0], [0, 0]]: the bound sqrt(||H_1||^2 + ||H_2||^2) = 5 exactly
    (>= 5, within 1e-11), on every box of a batch; and it covers the sampled sup of ||D2f[u, v]|| (about 4.02)."""
    lo = np.array([[-1.0, -1.0], [0.5, 2.0], [-3.0, 0.0]])
    b = hess_norm(quadratic, lo, lo + 0.25)
    assert np.all(b >= 5.0) and np.all(b <= 5.0 * (1 + 1e-11))
    t = np.linspace(0, 2 * np.pi, 721)
    u = np.stack([np.cos(t), np.sin(t)], 1)
    vals = np.stack([6 * u[:, 0] * u[:, 1], 4 * u[:, 0] ** 2], 1)   # D2f[u, u]
    assert np.linalg.norm(vals, axis=1).max() <= b.min()


def test_ball_bound_around_a_centre_and_its_default_split(linear):
    """f = -x on the ball of radius 1/2 around (3, 4): sup ||f|| = 5.5 exactly.  The default split (about 4096
    sub-boxes, 64 per axis in 2-D) keeps the bound within the sub-box diagonal of it; in 14-D (4096^(1/14)
    rounds to 2, 2^14 > 8192) it falls back to one box, the bounding box: sup = the corner, sqrt(14) r."""
    b = bounds_ball(linear, 0.5, center=np.array([3.0, 4.0]))
    assert 5.5 <= b.f <= 5.5 + 1.0 * np.sqrt(2) / 64 + 1e-12
    assert 1.0 <= b.df <= 1.0 + 1e-11 and b.d2f <= 1e-150 and b.region == "ball r=0.5"
    s14 = from_equations([f"-x{i + 1}" for i in range(14)], name="linear14")
    b14 = bounds_ball(s14, 0.5)
    assert 0.5 * np.sqrt(14) <= b14.f <= 0.5 * np.sqrt(14) * (1 + 1e-14)


def test_ball_boxes_keep_every_box_that_meets_the_ball_in_exact_arithmetic():
    """n = 3, r = 1.1, split 6: corners such as (-2.2/3, -2.2/3, -1.1/3) lie on the sphere in real arithmetic; for
    some of them the float sum of squares exceeds fl(r)^2 although the exact one does not (such boxes were dropped:
    the ball points in them had no bound)."""
    n, r, split = 3, 1.1, 6
    edges = np.linspace(-r, r, split + 1)
    kept = {tuple(b) for b in np.hstack(ball_boxes(n, r, split))}
    for idx in np.ndindex(*(split,) * n):
        lo, hi = edges[list(idx)], edges[[i + 1 for i in idx]]
        nearest = np.clip(0.0, lo, hi)
        if sum(Fraction(v) ** 2 for v in nearest) <= Fraction(r) ** 2:
            assert tuple(np.hstack([lo, hi])) in kept


def test_ball_boxes_around_a_centre_enclose_the_exact_shifted_boxes():
    """`e + c` is rounded outward: the shifted boxes hold the exact shifted grid, so their union covers the exact
    ball around c (rounding to nearest put the outer faces up to half an ulp inside c +- r)."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        c, r = rng.uniform(-1, 1, 2), float(rng.uniform(0.1, 1))
        lo0, hi0 = ball_boxes(2, r, 4)
        lo, hi = ball_boxes(2, r, 4, c)
        assert lo.shape == lo0.shape
        for k, i in np.ndindex(*lo.shape):
            assert Fraction(lo[k, i]) <= Fraction(lo0[k, i]) + Fraction(c[i])
            assert Fraction(hi[k, i]) >= Fraction(hi0[k, i]) + Fraction(c[i])
        assert np.all(hi - lo <= hi0 - lo0 + 4 * np.spacing(np.abs(c) + r))
