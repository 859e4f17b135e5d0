"""QuadraticCandidate's cell bounds against the documented formulas, and their soundness where they are tight.

`cell_bounds` is what the verifier relies on (V range, gradient and Hessian sups of a box): each output is checked
against a plain numpy rendering of the module docstring's formulas with the stated round-off allowances, and the
V range against exact rational values at the box's corners and at the point of the box nearest the origin.
"""

from fractions import Fraction

import numpy as np
import pytest

from certroa.certificates.quadratic.candidate import QuadraticCandidate

SUM, EIG = 1e-12, 1e-9
EPS = np.finfo(float).eps


def _P(n=3, seed=0, cond=50.0):
    rng = np.random.default_rng(seed)
    U = np.linalg.qr(rng.standard_normal((n, n)))[0]
    P = U @ np.diag(np.geomspace(1.0, cond, n)) @ U.T
    return 0.5 * (P + P.T)


def _boxes(n, m=200, seed=1):
    rng = np.random.default_rng(seed)
    z = rng.uniform(-1, 1, (m, n))
    h = rng.uniform(0.0, 0.3, (m, n)) * rng.uniform(0, 1, (m, 1)) ** 2
    h[:20] = rng.uniform(0.5, 2.0, (20, n))  # boxes around the origin (dist = 0)
    return z - h, z + h


def _exact_v(P, x):
    F = [[Fraction(float(v)) for v in row] for row in P]
    X = [Fraction(float(v)) for v in x]
    return sum(X[i] * F[i][j] * X[j] for i in range(len(X)) for j in range(len(X)))


def test_eigen_bounds_and_factor():
    P = _P(4, cond=1e3)
    cand = QuadraticCandidate(P)
    eig = np.linalg.eigvalsh(cand.P)
    e = 8 * 4 * EPS * eig[-1]
    assert cand.lam_min == pytest.approx(eig[0] * (1 - EIG) - e, rel=1e-15)
    assert cand.lam_max == pytest.approx(eig[-1] * (1 + EIG) + e, rel=1e-15)
    lam, U = np.linalg.eigh(cand.P)
    np.testing.assert_allclose(cand.R.T @ cand.R, cand.P, rtol=1e-12, atol=1e-12)
    r_err = (np.linalg.norm(cand.P - cand.R.T @ cand.R, "fro") + 8 * 6 * EPS * np.abs(lam).sum()) * (1 + 1e-9)
    assert cand.r_err == pytest.approx(r_err, rel=1e-6)
    np.testing.assert_array_equal(cand.absP, np.abs(cand.P))
    np.testing.assert_allclose(QuadraticCandidate(np.array([[2.0, 1.0], [0.0, 2.0]])).P, [[2, 0.5], [0.5, 2]])


@pytest.mark.parametrize("n", [2, 3])
def test_cell_bounds_are_the_documented_formulas(n):
    # n = 3: mixed signs, so ||P||_2 = 4 < || |P| ||_2 = 5 and each gradient bound is the smaller on some boxes
    cand = QuadraticCandidate(_P(n) if n == 2 else np.array([[3.0, 1, 1], [1, 3, -1], [1, -1, 3]]))
    lo, hi = _boxes(n)
    cb = cand.cell_bounds(lo, hi)
    P, aP = cand.P, np.abs(cand.P)
    z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    Pz = z @ P
    vz = np.sum(z * Pz, 1)
    vabs = np.einsum("mi,ij,mj->m", np.abs(z), aP, np.abs(z))
    lin = 2 * np.sum(np.abs(Pz) * h, 1)
    quad = np.einsum("mi,ij,mj->m", h, aP, h)
    dist = np.linalg.norm(np.clip(0.0, lo, hi), axis=1)
    w, sp = z @ cand.R.T, h @ np.abs(cand.R).T
    sp = sp * (1 + SUM) + SUM * (np.abs(z) @ np.abs(cand.R).T) + 1e-300
    dd = np.maximum(np.maximum(w - sp, -(w + sp)), 0.0)
    factor = np.sum(dd * dd, 1) * (1 - SUM) - cand.r_err * np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2, 1)
    v_lo = np.maximum.reduce([vz - lin - SUM * (vabs + lin), max(cand.lam_min, 0) * dist**2 * (1 - SUM),
                              np.zeros(len(z)), factor])
    v_hi = (vz + lin + quad) * (1 + SUM) + SUM * vabs
    g = 2 * np.minimum(np.linalg.norm(Pz, axis=1) + cand.lam_max * np.linalg.norm(h, axis=1),
                       np.linalg.norm(np.abs(Pz) + h @ aP, axis=1)) * (1 + SUM)
    for got, want in ((cb.v_lo, v_lo), (cb.v_hi, v_hi), (cb.grad_sup, g)):
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-300)
    np.testing.assert_allclose(cb.hess_sup, 2 * cand.lam_max, rtol=1e-15)
    # each lower bound decides some boxes, and each gradient bound some
    parts = np.stack([vz - lin - SUM * (vabs + lin), max(cand.lam_min, 0) * dist**2, factor])
    assert set(np.argmax(parts, 0)) == {0, 1, 2} and np.any(v_lo == 0)
    g1 = np.linalg.norm(Pz, axis=1) + cand.lam_max * np.linalg.norm(h, axis=1)
    g2 = np.linalg.norm(np.abs(Pz) + h @ aP, axis=1)
    assert np.any(g2 < g1) and (n == 2 or np.any(g1 < g2))


def test_value_range_encloses_exact_corners_and_nearest_point():
    """Exact rationals: V at every corner (the max is at a corner) and at a point where V is least on the box."""
    cand = QuadraticCandidate(_P(2, seed=3, cond=10.0))
    lo, hi = _boxes(2, m=120, seed=4)
    cb = cand.cell_bounds(lo, hi)
    for k in range(len(lo)):
        corners = [(lo[k, 0], lo[k, 1]), (lo[k, 0], hi[k, 1]), (hi[k, 0], lo[k, 1]), (hi[k, 0], hi[k, 1])]
        vmax = max(_exact_v(cand.P, c) for c in corners)
        g = np.stack(np.meshgrid(np.linspace(lo[k, 0], hi[k, 0], 41), np.linspace(lo[k, 1], hi[k, 1], 41)), -1)
        x = g.reshape(-1, 2)[np.argmin(cand.value(g.reshape(-1, 2)))]
        assert cb.v_lo[k] <= _exact_v(cand.P, x) and vmax <= cb.v_hi[k]


def test_quad_lower_for_indefinite_Q_is_the_documented_bound():
    rng = np.random.default_rng(5)
    Q = rng.standard_normal((3, 3))
    Q = 0.5 * (Q + Q.T)
    lam = np.linalg.eigvalsh(Q)[0] - 1e-9
    assert lam < 0
    lo, hi = _boxes(3, m=100, seed=6)
    got = QuadraticCandidate._quad_lower(Q, lam, lo, hi)
    from test_quadratic_lie_exact import _quad_lower_reference  # the docstring's formula, both signs of lam

    np.testing.assert_allclose(got, _quad_lower_reference(Q, lam, lo, hi), rtol=1e-13, atol=1e-300)
    # sampled: the bound holds
    for k in range(len(lo)):
        X = rng.uniform(lo[k], hi[k], (300, 3))
        assert np.einsum("mi,ij,mj->m", X, Q, X).min() >= got[k]


def test_identity_rebuilds_the_candidate_for_recheck():
    """`identity()` is what a proof record stores; the recheck rebuilds the candidate from it (its `P`)."""
    from certroa.certificates.recheck_kinds import _candidate
    from certroa.digest import array_digest

    cand = QuadraticCandidate(_P(3))
    ident = cand.identity()
    assert ident["type"] == "quadratic" and ident["digest"] == array_digest(cand.P)
    back, why = _candidate(ident, None, None)
    assert why == "" and isinstance(back, QuadraticCandidate)
    np.testing.assert_array_equal(back.P, cand.P)


@pytest.mark.parametrize("angle", [0.3, 0.5, 1.1])
def test_contract_keeps_points_on_the_thin_axis_of_an_ill_conditioned_P(angle):
    """cond(P) = 1e12: the float eigenvalue of the thin axis is off by ~eps ||P|| (1e-4 relative), so `|R x|^2`
    can exceed `x^T P x` by that much; the factorisation allowance `r_err |x|^2` must keep every point of
    `{x^T P x <= c}`.  Points on the exact thin axis (40-digit eigenvector of the float P), exactly inside."""
    import mpmath

    c, s = np.cos(angle), np.sin(angle)
    U = np.array([[c, -s], [s, c]])
    P = U @ np.diag([1.0, 1e-12]) @ U.T
    cand = QuadraticCandidate(0.5 * (P + P.T))
    mp = mpmath.MPContext()
    mp.dps = 40
    E, Q = mp.eigsy(mp.matrix([[mp.mpf(float(v)) for v in row] for row in cand.P]))
    k = int(np.argmin([float(E[i]) for i in range(2)]))
    level = 2.0
    for frac in (1 - 1e-9, 1 - 1e-6, 0.5):
        t = mp.sqrt(level * frac / E[k])
        x = np.array([float(Q[0, k] * t), float(Q[1, k] * t)])
        assert _exact_v(cand.P, x) <= Fraction(level)
        for box in ((x, x), (x - 1e-3 * np.abs(x), x + 1e-3 * np.abs(x))):
            lo, hi = cand.contract(box[0][None], box[1][None], level)
            assert np.all(lo[0] <= x) and np.all(x <= hi[0]), (frac, box)


@pytest.mark.parametrize("P", [np.eye(2), np.diag([4.0, 0.25]), np.array([[2.0, 0.5], [0.5, 1.0]])])
def test_contract_keeps_boundary_points(P):
    """Points exactly on `{x^T P x = c}` (exact rationals), in boxes that reach past them: `contract` keeps each
    (the slab pads of 1e-12 are what keep a point whose float image lands a hair outside)."""
    cand = QuadraticCandidate(P)
    level, pts = 1.0, []
    for ang in np.linspace(0, 2 * np.pi, 24, endpoint=False):
        d = np.array([np.cos(ang), np.sin(ang)])
        x = d / np.sqrt(d @ cand.P @ d)
        for _ in range(8):  # step inwards until exactly inside or on
            if _exact_v(cand.P, x) <= Fraction(level):
                break
            x = np.nextafter(x, 0.0)
        assert _exact_v(cand.P, x) <= Fraction(level)
        lo, hi = cand.contract(np.array([x - 0.3 * np.abs(d)]), np.array([x + 0.3 * np.abs(d)]), level)
        assert np.all(lo[0] <= x) and np.all(x <= hi[0]), ang
        pts.append(x)
    X = np.array(pts)  # all boxes in one batch: each box's own sums
    D = 0.3 * np.abs(X) + 0.01
    lo, hi = cand.contract(X - D, X + D, level)
    assert np.all(lo <= X) and np.all(X <= hi)
    far = np.array([[-100.0, -100.0]])  # a box far outside in the batch: its sums must not enter the others'
    lo, hi = cand.contract(np.vstack([X - D, far - 1]), np.vstack([X + D, far + 1]), level)
    assert np.all(lo[:-1] <= X) and np.all(X <= hi[:-1]) and np.all(lo[-1] > hi[-1])


def _system(a, name):
    """`x' = -a x + x^3 / 3` per coordinate (2-D), a smooth field with cubic terms."""
    import casadi as ca

    from certroa.systems.system import System

    x = ca.SX.sym("x", 2)
    return System(x, ca.vertcat(-a * x[0] + x[0] ** 3 / 3, -a * x[1] - x[0] * x[1]), name)


@pytest.mark.parametrize("second_order", [True, False])
def test_lie_bounds_of_one_candidate_on_two_systems(second_order):
    """One candidate used with two systems (the tapes are cached per system): each system gets its own bound,
    the same as a fresh candidate's, finite on every box, and above sampled values of 2 x^T P f(x)."""
    P = np.array([[2.0, 0.3], [0.3, 1.0]])
    rng = np.random.default_rng(7)
    z = rng.uniform(-0.8, 0.8, (40, 2))
    lo, hi = z - 0.05, z + 0.05
    shared = QuadraticCandidate(P, second_order=second_order)
    for a in (1.0, 0.2):
        sys_a = _system(a, f"a{a}")
        got = shared.lie_upper(sys_a, lo, hi)
        fresh = QuadraticCandidate(P, second_order=second_order).lie_upper(sys_a, lo, hi)
        np.testing.assert_array_equal(got, fresh)
        assert np.all(np.isfinite(got))
        for k in range(len(lo)):
            X = np.vstack([rng.uniform(lo[k], hi[k], (200, 2)), lo[k], hi[k]])
            assert shared.lie(sys_a, X).max() <= got[k]
