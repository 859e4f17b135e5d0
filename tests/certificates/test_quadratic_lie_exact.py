"""QuadraticCandidate's three Lie-derivative bounds against the documented formulas, and above sampled values.

`g(x) = 2 x^T P f(x)`.  Each bound (`_second_order_upper` with and without the level multiplier,
`_remainder_upper`, `_taylor_upper`) and its matrix `Q = -(A^T P + P A)` (`_q_matrix`) is checked against a plain
numpy rendering of its docstring's formula with the stated round-off allowances (rtol 1e-14, so a dropped or
inverted allowance of 1e-12 shows), its ingredients taken from tapes built here (not the candidate's), and against
sampled values of g on each box.  The field has `f(0) != 0` and a linear part `A != Df(0)` (both allowed: no
bound assumes either), an off-diagonal P with mixed signs, and boxes near and far from the origin, so every term
of each formula is non-zero somewhere.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from certroa.certificates.quadratic.candidate import QuadraticCandidate
from certroa.systems.bounds import f_norm, hess_norm, offset_norm
from certroa.systems.system import System
from certroa.systems.tape import Tape

SUM, EIG = 1e-12, 1e-9
EPS = np.finfo(float).eps
P3 = np.array([[3.0, 1.0, 1.0], [1.0, 3.0, -1.0], [1.0, -1.0, 3.0]])


def _system(offset: float = 2e-3, shift=None) -> System:
    """A smooth 3-D field with destabilising cubic terms (g grows outwards beyond |x| ~ 1) and a sine,
    `f(0) = offset (1, -1, 0.5)`, and `A = Df(0) + shift`."""
    x = ca.SX.sym("x", 3)
    f = ca.vertcat(-x[0] + 0.5 * x[1] + x[0] ** 3 + offset,
                   -2 * x[1] + x[0] * x[2] + 0.3 * ca.sin(x[2]) + x[1] ** 3 - offset,
                   -1.5 * x[2] - 0.4 * x[0] * x[1] + 0.2 * x[1] ** 2 + 0.5 * offset)
    system = System(x, f, "lie_exact", check_equilibrium=False)
    if shift is not None:
        system.A = system.A + np.asarray(shift)  # any A: g = -x^T Q x + 2 (P x) . (f - A x) is an identity
    return system


def _boxes(m=60, seed=3):
    rng = np.random.default_rng(seed)
    z = rng.uniform(-0.9, 0.9, (m, 3))
    z[:10] *= 0.05  # near the origin, where the Taylor form around 0 is tight
    z[10:25] *= 1.6 / np.linalg.norm(z[10:25], axis=1, keepdims=True)  # where g grows outwards: the multiplier
    h = rng.uniform(0.01, 0.25, (m, 3))
    z[25:30], h[25:30] = np.sign(z[25:30]) * 1.0, 0.8  # wide boxes off the origin: the eigenvalue bound decides
    return z - h, z + h


def _g(P, system, X):
    return 2.0 * np.einsum("mi,ij,mj->m", X, P, system.f(X))


def _samples(lo, hi, k, rng, m=300):
    corners = np.array(np.meshgrid(*zip(lo[k], hi[k], strict=True), indexing="ij")).reshape(3, -1).T
    return np.vstack([rng.uniform(lo[k], hi[k], (m, 3)), corners])


def _q_reference(P, A):
    n = P.shape[0]
    Q = -(A.T @ P + P @ A)
    Q = 0.5 * (Q + Q.T)
    lam_max = np.linalg.eigvalsh(P)[-1] * (1 + EIG) + 8 * n * EPS * np.linalg.eigvalsh(P)[-1]
    lam = np.linalg.eigvalsh(Q)[0] - EIG * np.linalg.norm(Q, 2) - 4 * n * EPS * np.linalg.norm(A, 2) * lam_max
    aA, aP = np.abs(A), np.abs(P)
    q_err = 2 * (n + 2) * EPS * np.linalg.norm(aA.T @ aP + aP @ aA, 2) * (1 + 1e-9)
    return Q, lam, q_err


def _quad_lower_reference(Q, lam, lo, hi):
    z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    aQ = np.abs(Q)
    Qz = z @ Q
    lin = 2 * np.sum(np.abs(Qz) * h, 1)
    off = aQ - np.diag(np.diag(aQ))
    dd = np.maximum(np.sum(np.minimum(np.diag(Q), 0) * h * h, 1) - np.einsum("mi,ij,mj->m", h, off, h),
                    min(lam, 0.0) * np.sum(h * h, 1))
    dd_abs = np.einsum("mi,ij,mj->m", h, aQ, h) + abs(min(lam, 0.0)) * np.sum(h * h, 1)
    qabs = np.einsum("mi,ij,mj->m", np.abs(z), aQ, np.abs(z))
    centred = np.sum(z * Qz, 1) - lin + dd - SUM * (qabs + lin + dd_abs)
    if lam >= 0:
        eig = lam * np.sum(np.clip(0.0, lo, hi) ** 2, 1) * (1 - SUM)
    else:
        eig = lam * np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2, 1) * (1 + SUM)
    return np.maximum(centred, eig)


@pytest.mark.parametrize("shift", [None, [[0.0, 0.9, 0.0], [0.0, 0.0, 0.0], [0.7, 0.0, 1.2]]])
def test_q_matrix_and_its_eigenvalue_bound(shift):
    """`_q_matrix`: Q, the lower bound of lambda_min(Q) (Weyl slack) and the product round-off q_err; with the
    shifted A, Q is indefinite (the `lam < 0` branch of `_quad_lower`)."""
    system = _system(shift=shift)
    cand = QuadraticCandidate(P3)
    Q, lam, q_err = cand._q_matrix(system)
    Qr, lamr, q_errr = _q_reference(cand.P, system.A)
    np.testing.assert_array_equal(Q, Qr)
    np.testing.assert_allclose([lam, q_err], [lamr, q_errr], rtol=1e-13, atol=0)  # q_err ~ 1e-14: no abs slack
    assert lam < np.linalg.eigvalsh(Q)[0]
    assert (lam < 0) == (shift is not None)
    lo, hi = _boxes()
    got = cand._quad_lower(Q, lam, lo, hi)
    np.testing.assert_allclose(got, _quad_lower_reference(Q, lam, lo, hi), rtol=1e-14, atol=1e-300)
    if lam > 0:  # the eigenvalue bound `lam dist(0, box)^2` is the larger one on the wide boxes off the origin
        assert np.all(got[25:30] == lam * np.sum(np.clip(0.0, lo, hi)[25:30] ** 2, 1) * (1 - SUM))
        assert np.all(got[25:30] > 0)


def _second_order_reference(cand, system, lo, hi, level):
    x = system.x_sym
    g = 2.0 * ca.mtimes([x.T, ca.DM(cand.P), system.f_expr])
    t1, t2 = Tape(x, ca.vertcat(g, ca.gradient(g, x))), Tape(x, ca.hessian(g, x)[0])
    z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    m, n = z.shape
    a, b = (v.reshape(m, -1) for v in t1.interval(z, z))
    Hl, Hh = (v.reshape(m, n, n) for v in t2.interval(lo, hi))

    def bound(g_hi, glo, ghi, Hlo, Hhi):
        lin = np.sum(np.maximum(np.abs(glo), np.abs(ghi)) * h, 1)
        Hm = np.where(~np.eye(n, dtype=bool), np.maximum(np.abs(Hlo), np.abs(Hhi)), np.maximum(Hhi, 0.0))
        quad = 0.5 * np.einsum("mi,mij,mj->m", h, Hm, h)
        return g_hi + (lin + quad) * (1 + SUM) + SUM * np.abs(g_hi)

    plain = bound(b[:, 0], a[:, 1:], b[:, 1:], Hl, Hh)
    if level is None:
        return plain, plain
    gv = 2.0 * z @ cand.P
    gm = 0.5 * (a[:, 1:] + b[:, 1:])
    lam = np.maximum(0.0, np.sum(h * h * gm * gv, 1) / np.sum(h * h * gv * gv, 1))
    vz = np.sum(z * (z @ cand.P), 1)
    err = SUM * (np.abs(vz) + abs(level) + np.sum(np.abs(gv) * h, 1)) * lam
    shift = lam[:, None] * gv
    P2 = 2.0 * lam[:, None, None] * cand.P[None]
    mult = bound(b[:, 0] + lam * (level - vz) + err, a[:, 1:] - shift - SUM * np.abs(shift),
                 b[:, 1:] - shift + SUM * np.abs(shift), Hl - P2 - SUM * np.abs(P2), Hh - P2 + SUM * np.abs(P2))
    return np.minimum(plain, mult), mult


@pytest.mark.parametrize("level", [None, 0.05, 2.0])
def test_second_order_bound_is_the_documented_taylor_form(level):
    """`sup g <= g_hi(z) + |grad g(z)| . h + rem / 2`; with a level c also the bound of `g + l (c - V)` (l by least
    squares), which bounds g on the part of the box in `{V <= c}` and is the smaller on some boxes."""
    system = _system()
    cand = QuadraticCandidate(P3)
    lo, hi = _boxes()
    got = cand._second_order_upper(system, lo, hi, level)
    want, mult = _second_order_reference(cand, system, lo, hi, level)
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-300)
    if level is not None:
        plain = cand._second_order_upper(system, lo, hi, None)
        assert np.any(got < plain - 1e-6)  # the multiplier matters on some boxes
    rng = np.random.default_rng(9)
    for k in range(len(lo)):
        X = _samples(lo, hi, k, rng)
        if level is not None:
            X = X[cand.value(X) <= level]
        if len(X):
            assert _g(cand.P, system, X).max() <= got[k]


@pytest.mark.parametrize("shift", [None, [[0.0, 0.9, 0.0], [0.0, 0.0, 0.0], [0.7, 0.0, 1.2]]])
def test_remainder_bound_is_the_documented_mean_value_form(shift):
    """`g = -x^T Q x + 2 (P x) . r(x)`, `r(x) in r(z) + [Df - A]_box (x - z)`, `P x in P z +- |P| h`."""
    system = _system(shift=shift)
    cand = QuadraticCandidate(P3)
    lo, hi = _boxes()
    got = cand._remainder_upper(system, lo, hi)
    A = system.A
    Q, lam, q_err = _q_reference(cand.P, A)
    z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    q_lo = _quad_lower_reference(Q, lam, lo, hi) - q_err * np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2, 1)
    flo, fhi = Tape(system.x_sym, system.f_expr).interval(z, z)
    jlo, jhi = Tape(system.x_sym, ca.jacobian(system.f_expr, system.x_sym)).interval(lo, hi)
    jlo, jhi = jlo.reshape(-1, 3, 3), jhi.reshape(-1, 3, 3)
    slack = 1e-13 * (np.abs(z) @ np.abs(A).T)
    spread = np.einsum("mij,mj->mi", np.maximum(np.abs(jlo - A), np.abs(jhi - A)), h) * (1 + SUM)
    r_lo, r_hi = flo.reshape(-1, 3) - z @ A.T - slack - spread, fhi.reshape(-1, 3) - z @ A.T + slack + spread
    ph = h @ np.abs(cand.P) * (1 + SUM)
    p_lo, p_hi = z @ cand.P - ph, z @ cand.P + ph
    prod = np.max([p_lo * r_lo, p_lo * r_hi, p_hi * r_lo, p_hi * r_hi], axis=0)
    np.testing.assert_allclose(got, (-q_lo + 2 * np.sum(prod, 1)) * (1 + SUM), rtol=1e-14, atol=1e-300)
    rng = np.random.default_rng(11)
    for k in range(len(lo)):
        assert _g(cand.P, system, _samples(lo, hi, k, rng)).max() <= got[k]


@pytest.mark.parametrize("shift", [None, [[0.0, 0.9, 0.0], [0.0, 0.0, 0.0], [0.7, 0.0, 1.2]]])
def test_taylor_bound_around_the_origin_is_the_documented_form(shift):
    """`||r(x)|| <= e0 + e1 ||x|| + (B2 / 2) ||x||^2` with `e0 >= ||f(0)||`, `e1 >= ||Df(0) - A||` and B2 over the
    hull of the boxes and 0; `g <= -q_lo + 2 sup||P x|| sup||r||`."""
    system = _system(shift=shift)
    cand = QuadraticCandidate(P3)
    lo, hi = _boxes()
    got = cand._taylor_upper(system, lo, hi)
    Q, lam, q_err = _q_reference(cand.P, system.A)
    z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    x2 = np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2, 1)
    q_lo = _quad_lower_reference(Q, lam, lo, hi) - q_err * x2
    hull = np.minimum(lo.min(0), 0.0)[None], np.maximum(hi.max(0), 0.0)[None]
    b2 = hess_norm(system, *hull)[0]
    zero = np.zeros((1, 3))
    e0, e1 = f_norm(system, zero, zero)[0], offset_norm(system, system.A, zero, zero)[0]
    assert e0 > 1e-3 and (e1 > 0.5) == (shift is not None)  # every term of r_sup counts
    Pz, aP = z @ cand.P, np.abs(cand.P)
    px = np.minimum(np.linalg.norm(Pz, axis=1) + cand.lam_max * np.linalg.norm(h, axis=1),
                    np.linalg.norm(np.abs(Pz) + h @ aP, axis=1))
    assert np.any(px < np.linalg.norm(Pz, axis=1) + cand.lam_max * np.linalg.norm(h, axis=1))
    r_sup = 2 * e0 + 2 * e1 * np.sqrt(x2) * (1 + SUM) + b2 * x2
    np.testing.assert_allclose(got, (-q_lo + px * r_sup) * (1 + SUM), rtol=1e-14, atol=1e-300)
    rng = np.random.default_rng(13)
    for k in range(len(lo)):
        assert _g(cand.P, system, _samples(lo, hi, k, rng)).max() <= got[k]


def test_every_bound_of_a_rotation_stays_at_or_above_its_exact_zero():
    """`f = A x`, A a rotation, `P = I`: `g = 2 x^T A x = 0` exactly, and `Q = -(A^T + A) = 0` in float too, so the
    only thing keeping `-x^T Q x` bounds at or above 0 is the allowance for the round-off of the products that form
    Q (`q_err |x|^2`) and the Weyl slack of its eigenvalue: each bound must be >= 0 (the exact sup), and the Taylor
    bound around 0 (f(0), Df(0) - A and D2f all exactly 0) is then the allowance itself."""
    x = ca.SX.sym("x", 2)
    system = System(x, ca.vertcat(x[1], -x[0]), "rotation", check_equilibrium=False)  # a centre, not a SEP
    cand = QuadraticCandidate(np.eye(2))
    rng = np.random.default_rng(17)
    z = rng.uniform(-2.0, 2.0, (40, 2))
    h = rng.uniform(0.01, 0.5, (40, 2))
    lo, hi = z - h, z + h
    Q, lam, q_err = cand._q_matrix(system)
    assert np.all(Q == 0) and lam < 0 < q_err
    bounds = {"taylor": cand._taylor_upper(system, lo, hi), "remainder": cand._remainder_upper(system, lo, hi),
              "second order": cand._second_order_upper(system, lo, hi), "lie_upper": cand.lie_upper(system, lo, hi)}
    for name, b in bounds.items():
        assert np.all(b >= 0), name
    x2 = np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2, 1)
    q_lo = _quad_lower_reference(Q, lam, lo, hi) - q_err * x2
    assert np.all(-q_lo >= q_err * x2)
    np.testing.assert_allclose(bounds["taylor"], -q_lo * (1 + SUM), rtol=1e-12, atol=1e-250)
