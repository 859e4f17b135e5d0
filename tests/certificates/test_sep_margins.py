"""The SEP neighbourhood's rigorous constants (certificates/sep_neighbourhood.py) against exact references.

Each helper of the Taylor proof claims an inequality; here each is checked against 40-50 digit mpmath or exact
rational (`fractions`) values, at inputs where the claim has little slack: ill-conditioned matrices for the
eigenvalue bounds (LAPACK's absolute error ~ eps ||M|| is then far above the relative slack on lambda_min), the
exact float residual of `A^T P + P A`, and near-cancellation `sqrt(lam_p) r ~ sqrt(||P||) r_eq` for the inscribed
level (a relative error of 1e-16 in one term is then a relative error of 1e-7 in the difference).  Systems: the
cubic `x1' = -x1 + x1^3` (B2 = 6 r exactly) and the offset quadratic `x1' = -x1 + 1e9 x1^2 + 1e-10`, whose
equilibrium x* = 1.13e-10 makes `Df(x*) - Df(0) = 2e9 x*` = 0.23 (the Jacobian offset e1 is not negligible there).
"""

import importlib
from fractions import Fraction

import casadi as ca
import mpmath as mp
import numpy as np
import pytest

from certroa.digest import array_digest
from certroa.errors import ModelError, VerificationError
from certroa.regions.proof import check
from certroa.systems import generic
from certroa.systems.bounds import bounds_ball
from certroa.systems.generic import from_equations

sep = importlib.import_module("certroa.certificates.sep_neighbourhood")  # the package re-exports the function
EPS = np.finfo(np.float64).eps
mp.mp.dps = 50


def _mp_eigs(M):
    return sorted(mp.eigsy(mp.matrix(np.asarray(M, float).tolist()), eigvals_only=True))


@pytest.fixture(scope="module")
def cubic():
    return generic(lambda x: ca.vertcat(-x[0] + x[0] ** 3, -x[1]), 2, name="cubic")


@pytest.fixture(scope="module")
def offset():
    return from_equations(["-x1 + 1e9*x1**2 + 1e-10", "-x2"], name="offset_equilibrium")


def test_a_lyapunov_solution_that_is_not_positive_definite_is_refused():
    msg = r"^Lyapunov equation gave a P that is not positive definite; is Df\(0\) Hurwitz\?$"
    with pytest.raises(ModelError, match=msg):
        sep.lyapunov_matrix(np.eye(2), np.eye(2))  # A = I: P = -I / 2
    with pytest.raises(ModelError, match=msg):
        sep.lyapunov_matrix(-np.eye(2), np.diag([0.0, 1.0]))  # P = diag(0, 1/2): singular, not positive definite
    np.testing.assert_allclose(sep.lyapunov_matrix(-np.eye(2), np.diag([2.0, 1.0])), np.diag([1.0, 0.5]), rtol=1e-15)


# -- eigenvalue bounds ------------------------------------------------------------------------------------------------
def test_eig_bounds_enclose_exact_eigenvalues_of_ill_conditioned_matrices():
    rng = np.random.default_rng(1)
    for t in range(60):
        n = 2 + t % 3
        Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
        d = np.sort(10.0 ** rng.uniform(-12, 3, n)) * (1e3 if t % 2 else 1.0)  # cond up to 1e15, ||M|| != 1
        M = (Q * d) @ Q.T
        M = 0.5 * (M + M.T)
        lo, hi = sep._eig_bounds(M)
        ev = _mp_eigs(M)
        assert mp.mpf(lo) <= ev[0] and mp.mpf(hi) >= ev[-1], (t, lo, ev[0])
        assert ev[0] - mp.mpf(lo) <= 1e-9 * abs(ev[0]) + 100 * n * EPS * abs(ev[-1])  # and not loose


def test_eig_bounds_are_tight_on_exact_matrices_and_cover_the_perturbation():
    lo, hi = sep._eig_bounds(np.array([[2.0, 1.0], [1.0, 2.0]]))  # eigenvalues 1 and 3
    assert 1.0 - 2e-9 < lo < 1.0 and 3.0 < hi < 3.0 + 4e-9
    lo, hi = sep._eig_bounds(np.diag([1.0, 2.0, 5.0]))
    assert 1.0 - 2e-9 < lo < 1.0 and 5.0 < hi < 5.0 + 6e-9
    # M + E with ||E||_2 <= err: E = diag(-err, 0, +err) reaches 1 - err and 5 + err
    lo, hi = sep._eig_bounds(np.diag([1.0, 2.0, 5.0]), 0.5)
    assert lo <= 0.5 and hi >= 5.5 and lo > 0.5 - 1e-8 and hi < 5.5 + 1e-8


def test_product_error_bounds_the_float_residual_of_the_lyapunov_product():
    rng = np.random.default_rng(4)
    for t in range(12):
        n = 2 + t % 3
        A = rng.standard_normal((n, n)) - 3.0 * np.eye(n)
        P = sep.lyapunov_matrix(A, np.eye(n))
        Qc = -(A.T @ P + P @ A)
        Qs = 0.5 * (Qc + Qc.T)  # what taylor_margin takes the eigenvalues of
        Af = [[Fraction(v) for v in row] for row in A.tolist()]
        Pf = [[Fraction(v) for v in row] for row in P.tolist()]
        D = np.array([[float(-sum(Af[k][i] * Pf[k][j] + Pf[i][k] * Af[k][j] for k in range(n)) - Fraction(Qs[i, j]))
                       for j in range(n)] for i in range(n)])
        assert np.abs(D).max() > 0  # the float product really errs here
        assert sep._product_error(A, P) >= np.linalg.norm(D, 2) * (1 + 1e-6), t


# -- the Taylor constants -------------------------------------------------------------------------------------------
def test_lam_q_covers_the_rounding_of_a_non_normal_lyapunov_product():
    # A = [[-1, a], [0, -1]] with a in [1e6, 1e7]: ||P|| ~ a^2, so A^T P + P A cancels from ~a^3 down to Q = I and
    # its float value errs by far more than the eigenvalue slack 1e-9 |lambda|: only _product_error covers that
    rng = np.random.default_rng(5)
    for _ in range(25):
        A = np.array([[-1.0 - 0.1 * rng.uniform(), 10.0 ** rng.uniform(6, 7)], [0.0, -1.0 - 0.1 * rng.uniform()]])
        system = generic(lambda x, A=A: ca.vertcat(A[0, 0] * x[0] + A[0, 1] * x[1], A[1, 1] * x[1]), 2,
                         name="nonnormal")
        np.testing.assert_array_equal(system.A, A)
        P = sep.lyapunov_matrix(A, np.eye(2))
        k = sep.taylor_margin(system, P)
        Af = [[Fraction(v) for v in row] for row in A.tolist()]
        Pf = [[Fraction(v) for v in row] for row in P.tolist()]
        Qe = [[-sum(Af[m][i] * Pf[m][j] + Pf[i][m] * Af[m][j] for m in range(2)) for j in range(2)] for i in range(2)]
        a, b, d = (mp.mpf(q.numerator) / q.denominator for q in (Qe[0][0], Qe[0][1], Qe[1][1]))
        assert mp.mpf(k["lam_q"]) <= (a + d) / 2 - mp.sqrt(((a - d) / 2) ** 2 + b * b)


def test_taylor_margin_is_below_its_exact_formula(offset):
    A = offset.A
    P = sep.lyapunov_matrix(A, np.eye(2))
    k = sep.taylor_margin(offset, P)
    lo, hi = offset.equilibrium_box
    np.testing.assert_array_equal(k["eq_lo"], lo)
    np.testing.assert_array_equal(k["eq_hi"], hi)
    assert k["r_eq"] == offset.equilibrium_radius
    # Df(y) - A = diag(2e9 y1, 0): its norm on the equilibrium box is 2e9 max|y1| (0.225)
    e1_exact = 2e9 * mp.mpf(max(abs(lo[0]), abs(hi[0])))
    assert mp.mpf(k["e1"]) >= e1_exact and k["e1"] < float(e1_exact) * (1 + 1e-6) + 1e-12
    assert 0.22 < k["e1"] < 0.23
    Af = [[Fraction(v) for v in row] for row in A.tolist()]
    Pf = [[Fraction(v) for v in row] for row in P.tolist()]
    Qe = [[-sum(Af[m][i] * Pf[m][j] + Pf[i][m] * Af[m][j] for m in range(2)) for j in range(2)] for i in range(2)]
    lam_q = _mp_eigs(np.array([[float(v) for v in row] for row in Qe]))[0]
    assert mp.mpf(k["lam_q"]) <= lam_q and k["lam_q"] > float(lam_q) * (1 - 1e-8)
    ev_p = _mp_eigs(P)
    assert mp.mpf(k["lam_p"]) <= ev_p[0] and mp.mpf(k["p_norm"]) >= ev_p[-1]
    exact = mp.mpf(k["lam_q"]) - 2 * mp.mpf(k["p_norm"]) * mp.mpf(k["e1"])
    assert mp.mpf(k["margin"]) <= exact and k["margin"] > float(exact) * (1 - 1e-14)


def test_a_jacobian_offset_that_eats_the_decrease_is_refused():
    # x* = 4e-10 here (1e9 x^2 - x + 2.4e-10 = 0), so Df(x*) - A = 2e9 x* = 0.8: with Q = I (P = I/2, lam_q = 1,
    # ||P|| = 1/2) the margin 1 - 2 (1/2) e1 is 0.2; with Q = diag(1, 0.05) it is 0.05 - 0.8 < 0
    s = from_equations(["-x1 + 1e9*x1**2 + 2.4e-10", "-x2"], name="eaten")
    k = sep.taylor_margin(s, sep.lyapunov_matrix(s.A, np.eye(2)))
    assert 0.19 < k["margin"] < 0.21
    with pytest.raises(ModelError, match=r"^the linearisation's Lyapunov decrease is not strict; cannot certify a SEP "
                                         r"neighbourhood$"):
        sep.taylor_margin(s, sep.lyapunov_matrix(s.A, np.diag([1.0, 0.05])))


def test_radius_bound_is_below_the_exact_radius(cubic):
    P = sep.lyapunov_matrix(cubic.A, np.eye(2))
    k = sep.taylor_margin(cubic, P)
    for r in (0.1, 1.0 / 3.0, 0.7):
        b2, r_star = sep.radius_bound(cubic, k, r)
        assert b2 >= 6.0 * (r + k["r_eq"])  # sup |d2 f1 / dx1^2| = 6 |x1| on the ball of radius r + r_eq
        assert b2 == bounds_ball(cubic, np.nextafter(np.nextafter(r + k["r_eq"], 1.0), 1.0)).d2f
        exact = mp.mpf(k["margin"]) / (mp.mpf(k["p_norm"]) * mp.mpf(b2))
        assert mp.mpf(r_star) <= exact and r_star > float(exact) * (1 - 1e-14)
    # x* = -1e-10 (to 1e-30) for x1' = -x1 + x1^3 - 1e-10: the ball of radius r around x* reaches |x1| = r + r_eq
    moved = from_equations(["-x1 + x1**3 - 1e-10", "-x2"], name="moved_cubic")
    km = sep.taylor_margin(moved, sep.lyapunov_matrix(moved.A, np.eye(2)))
    assert 0.9e-10 < km["r_eq"] < 1e-9
    for r in (1e-8, 1e-6):
        b2, _ = sep.radius_bound(moved, km, r)
        assert b2 >= 6.0 * (r + km["r_eq"])
    linear = generic(lambda x: ca.vertcat(-x[0] + 0.5 * x[1], -x[1]), 2, name="linear")
    kl = sep.taylor_margin(linear, sep.lyapunov_matrix(linear.A, np.eye(2)))
    b2, r_star = sep.radius_bound(linear, kl, 1.0)  # B2 is the replay's underflow allowance only
    assert 0.0 <= b2 < 1e-100 and r_star > 1e100


def test_inscribed_level_is_below_the_exact_level_even_under_cancellation():
    rng = np.random.default_rng(7)
    for t in range(1000):
        lam_p, p_norm, r = rng.uniform(0.1, 10.0), rng.uniform(0.1, 10.0), rng.uniform(0.1, 2.0)
        # r_eq just below sqrt(lam_p) r / sqrt(p_norm): the two terms of s cancel to 1e-3 .. 1e-12 of themselves
        r_eq = 0.0 if t % 4 == 0 else np.sqrt(lam_p) * r / np.sqrt(p_norm) * (1 - 10 ** rng.uniform(-12, -3))
        k = {"lam_p": lam_p, "p_norm": p_norm, "r_eq": r_eq}
        c0 = sep.inscribed_level(k, r)
        s = mp.sqrt(mp.mpf(lam_p)) * mp.mpf(r) - mp.sqrt(mp.mpf(p_norm)) * mp.mpf(r_eq)
        assert mp.mpf(c0) <= s * s, (t, k, r)
        if r_eq == 0.0:
            assert c0 > float(s * s) * (1 - 1e-14)  # tight when nothing cancels
    # s <= 0: the equilibrium box is as large as the ball, no ellipsoid fits
    assert sep.inscribed_level({"lam_p": 1.0, "p_norm": 1.0, "r_eq": 0.5}, 0.5) == 0.0
    assert sep.inscribed_level({"lam_p": 1.0, "p_norm": 4.0, "r_eq": 1.0}, 0.5) == 0.0


# -- the region and its record --------------------------------------------------------------------------------------
def test_the_record_states_what_the_taylor_proof_proved(cubic):
    Q = [[2.0, 0.0], [0.0, 1.0]]  # a plain list is accepted
    E = sep.sep_neighbourhood(cubic, Q=Q, rho=1.0)
    P = sep.lyapunov_matrix(cubic.A, np.asarray(Q))
    np.testing.assert_array_equal(E.P, P)
    k = sep.taylor_margin(cubic, P)
    r = E.evidence["radius"]
    b2, r_star = sep.radius_bound(cubic, k, r)
    # P = Q / 2 = diag(1, 1/2): lam_q = 1, ||P|| = 1, r* = 1 / (6 r): from rho = 1, r = 0.98 / 6, where r* = 1.02
    assert r <= r_star and r == pytest.approx(0.98 / 6, rel=1e-6)
    assert E.c == sep.inscribed_level(k, r) and E.c > 0
    assert (E.kind, E.status, E.name) == ("verified", "verified", "sep_neighbourhood")
    check(E, cubic)  # the proof record is valid for this system and this set
    rec = E.proof
    assert rec.kind == "sep_taylor" and rec.system == cubic.fingerprint and rec.children == ()
    claim = rec.claim
    assert claim["level"] == E.c and claim["radius"] == r and claim["B2"] == b2 and claim["P"] == array_digest(P)
    assert [list(x) for x in claim["equilibrium_box"]] == [k["eq_lo"].tolist(), k["eq_hi"].tolist()]
    assert "every trajectory from the ellipsoid converges to the unique equilibrium" in claim["statement"]
    assert rec.details == {"lambda_min_Q": k["lam_q"], "norm_P": k["p_norm"], "jacobian_offset": k["e1"],
                           "equilibrium_radius": k["r_eq"]}
    ev = E.evidence
    assert ev["method"].startswith("linearisation Lyapunov + Taylor remainder")
    assert (ev["B2"], ev["lambda_min_Q"], ev["norm_P"], ev["jacobian_offset"]) == (b2, k["lam_q"], k["p_norm"],
                                                                                  k["e1"])
    assert ev["equilibrium_box"] == [k["eq_lo"].tolist(), k["eq_hi"].tolist()] and ev["equilibrium_radius"] == k["r_eq"]
    np.testing.assert_array_equal(ev["Q"], Q)


def test_the_equilibrium_box_must_lie_inside_the_neighbourhood():
    # x* = 4e-10 (1e9 x^2 - x + 2.4e-10 = 0), margin 1 - 0.8 = 0.2, B2 = 2e9: r* = 2e-10 < r_eq, no ellipsoid fits
    s = from_equations(["-x1 + 1e9*x1**2 + 2.4e-10", "-x2"], name="too_far")
    with pytest.raises(VerificationError, match=r"^too_far: the SEP neighbourhood \(radius 1\.96e-10\) does not "
                                                r"contain the equilibrium box \(radius [0-9.]+e-10\) in its interior$"):
        sep.sep_neighbourhood(s)


def test_a_non_finite_second_derivative_bound_halves_the_radius():
    # 1e-300 exp(800 x1): the interval replay overflows (B2 = inf) on balls of radius >= 0.89, B2 is tiny below
    s = from_equations(["-x1 + 1e-300*(exp(800*x1) - 0.5*exp(800*x1))", "-x2"], name="overflow")
    assert sep.sep_neighbourhood(s, rho=1.5).evidence["radius"] == 0.75
    assert sep.sep_neighbourhood(s, rho=2.0).evidence["radius"] == 0.5


def test_the_default_weight_is_the_identity_and_rho_caps_the_radius(cubic):
    E = sep.sep_neighbourhood(cubic)
    np.testing.assert_array_equal(E.P, sep.lyapunov_matrix(cubic.A, np.eye(2)))
    np.testing.assert_array_equal(E.evidence["Q"], np.eye(2))
    # from rho = 0.1 the Taylor bound (r* = 1 / (3 * 0.1) > 0.1) accepts rho itself: the radius is rho
    assert sep.sep_neighbourhood(cubic, rho=0.1).evidence["radius"] == 0.1
    # from rho = 2: r* = 1 / 6, then shrink * r* = 0.163 is a fixed point (r* there is 2.04)
    assert sep.sep_neighbourhood(cubic, rho=2.0).evidence["radius"] == pytest.approx(0.98 / 6, rel=1e-6)
