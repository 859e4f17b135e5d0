"""Sharp references for the first-order Taylor models of `affine.py` (issue #20's mutation gate).

Each affine form `u(x) in c + g . d + [-e, e]` is checked at exact rational points of its box (every operation's
result must contain the exact result for every member of its inputs), and for tightness: the remainder is the
documented one plus round-off only, the coefficients are the exact first derivatives, and over small boxes the
bounds meet the first-order excess `sum_i |d_i u| w_i` up to O(w^2).
"""

from fractions import Fraction as Fr
from itertools import product

import casadi as ca
import mpmath as mp
import numpy as np
import pytest

from certroa.certificates.neural import affine as af
from certroa.certificates.neural.network import NetworkArrays
from certroa.regions import Ball, QuadraticSublevel
from certroa.systems import generic
from certroa.systems.interval import Interval


def _fr(v):
    return Fr(float(v))


def _rand_aff(g, m, n, shape=(), scale=1.0):
    c = g.standard_normal((m, *shape)) * scale
    return af.Aff(c, g.standard_normal((m, *shape, n)) * scale, np.abs(g.standard_normal((m, *shape))) * 0.1)


def _members(u, w, d, signs):
    """Exact values c + g . d + s e of the form u at offsets d `(n,)` (rational) and remainder signs s `(*S)`."""
    c, g, e = u.c, u.g, u.e
    out = np.empty(c.shape, dtype=object)
    for idx in np.ndindex(*c.shape):
        out[idx] = (_fr(c[idx]) + sum(_fr(gi) * di for gi, di in zip(g[idx], d[idx[0]], strict=True))
                    + signs[idx] * _fr(e[idx]))
    return out


def _contains(u, vals, d, tol=Fr(0)):
    """Every exact value lies in u's form at offset d (rational check)."""
    for idx in np.ndindex(*u.c.shape):
        lin = _fr(u.c[idx]) + sum(_fr(gi) * di for gi, di in zip(u.g[idx], d[idx[0]], strict=True))
        assert abs(vals[idx] - lin) <= _fr(u.e[idx]) + tol, idx


def _offsets(g, m, w, k):
    """k rational offsets per box: the corners and random points of [-w, w]."""
    n = w.shape[1]
    out = [[[s * _fr(wi) for s, wi in zip(sg, w[j], strict=True)] for j in range(m)]
           for sg in product((-1, 1), repeat=n)]
    for _ in range(k):
        r = g.uniform(-1, 1, (m, n)) * w
        out.append([[_fr(v) for v in r[j]] for j in range(m)])
    return out


def test_upper_and_lower_enclose_the_exact_extremes_tightly():
    g = np.random.default_rng(0)
    lo_, hi_ = np.array([0.0, -1.0, 1e300]), np.array([0.0, 3.0, 1e300])  # a constant holds its whole interval
    k = af.constant(Interval(lo_, hi_), 2)
    assert np.all(k.c - k.e <= lo_) and np.all(k.c + k.e >= hi_) and np.all(k.e >= 0.0) and not k.g.any()
    u = _rand_aff(g, 5, 3, scale=3.0)
    u.c[0], u.g[0], u.e[0] = 0.0, 0.0, 0.0  # the zero form: 0 must stay enclosed
    u.c[1] = 0.0  # a zero centre with a slope and a remainder: the extremes are exactly -+ (spread + e)
    w = g.uniform(0.01, 1.0, (5, 3))
    up, lo = u.upper(w), u.lower(w)
    for k in range(5):
        r = sum(abs(_fr(a)) * _fr(b) for a, b in zip(u.g[k], w[k], strict=True)) + _fr(u.e[k])
        top, bot = _fr(u.c[k]) + r, _fr(u.c[k]) - r
        slack = Fr(1e-12) * (abs(_fr(u.c[k])) + r) + Fr(1, 10**290)
        assert top <= _fr(up[k]) <= top + slack and bot - slack <= _fr(lo[k]) <= bot


def _scenario(g, kind, m, n, p):
    """Input forms (u, v), half-widths w and a map W for one of three adversarial scenarios:
    "random"; "aligned" (c >= 0, v.g and W positive multiples of u.g's signs: every documented remainder is attained
    at a corner with the remainders at +e, so any shrunk remainder misses an exact value); "big" (centres ~1e3,
    tiny boxes, exact inputs: the round-off margins dominate the remainder, so a shrunk margin misses)."""
    w = g.uniform(0.05, 0.6, (m, n)) if kind != "big" else np.full((m, n), 1e-7)
    scale = {"random": 2.0, "aligned": 1.0, "big": 1e3}[kind]
    u, v = _rand_aff(g, m, n, (p,), scale), _rand_aff(g, m, n, (p,), scale)
    W = g.standard_normal((4, p)) * 2
    if kind == "aligned":
        u.c, v.c = np.abs(u.c), np.abs(v.c)
        v.g = np.abs(v.g) * np.sign(u.g)
        W = np.abs(W)
    if kind == "big":
        u.e[:], v.e[:] = 0.0, 0.0
        u.g, v.g = u.g * 1e-3, v.g * 1e-3
    for x in (u, v):  # a zero row: the exact zero must stay enclosed (the absolute margins must be > 0)
        x.c[0], x.g[0], x.e[0] = 0.0, 0.0, 0.0
    return u, v, w, W


@pytest.mark.parametrize("kind", ["random", "aligned", "big"])
@pytest.mark.parametrize("op", ["mul", "square", "add", "total", "linear", "linear_b"])
def test_each_operation_contains_every_exact_result(op, kind):
    g = np.random.default_rng([ord(ch) for ch in op + kind])
    m, n, p = 3, 2, 3
    u, v, w, W = _scenario(g, kind, m, n, p)
    b = g.standard_normal(4)
    a_, b_ = 1.5, -0.75
    out = {"mul": lambda: af.mul(u, v, w), "square": lambda: af.square(u, w),
           "add": lambda: af.add(u, v, w, a_, b_), "total": lambda: af.total(u, 1, w),
           "linear": lambda: af.linear(W, u, w), "linear_b": lambda: af.linear(W, u, w, b)}[op]()
    for d in _offsets(g, m, w, 4):
        for su, sv in ((1, 1), (1, -1), (-1, 1), (-1, -1), (0, 0)):
            U = _members(u, w, d, np.full(u.c.shape, su))
            Vv = _members(v, w, d, np.full(v.c.shape, sv))
            if op == "mul":
                ref = U * Vv
            elif op == "square":
                ref = U * U
            elif op == "add":
                ref = U * _fr(a_) + Vv * _fr(b_)
            elif op == "total":
                ref = np.array([sum(U[j]) for j in range(m)], dtype=object)
            else:
                bias = [_fr(t) for t in b] if op == "linear_b" else [Fr(0)] * 4
                ref = np.array([[sum(_fr(W[o, i]) * U[j, i] for i in range(p)) + bias[o] for o in range(4)]
                                for j in range(m)], dtype=object)
            _contains(out, ref, d)
    assert out.g.shape == out.c.shape + (n,)


@pytest.mark.parametrize("fn", ["tanh", "sech2"])
def test_smooth_maps_contain_every_member_at_40_digits(fn):
    # inputs with large remainders and centres near the inflection points, where the second derivatives peak
    g = np.random.default_rng(14 if fn == "tanh" else 15)
    u = _rand_aff(g, 3, 2, (4,), 1.0)
    u.c[:, 0], u.c[:, 1] = 0.66, -0.66
    u.e[:] = np.abs(g.standard_normal((3, 4))) * 0.5
    w = g.uniform(0.1, 0.5, (3, 2))
    out = af.tanh(u, w) if fn == "tanh" else af.sech2(u, w)

    def phi(t):
        return mp.tanh(t) if fn == "tanh" else 1 - mp.tanh(t) ** 2

    # and exact inputs on small boxes, centred where |tanh'''| takes each of its shapes: the Taylor remainder
    # 0.5 |phi''| rho^2 is then nearly attained at the corners, so a curvature bound too small by a factor misses
    small = af.Aff(np.array([[1.5, -1.5, 0.3, 1.0]]), np.tile([1.0, 0.5], (1, 4, 1)), np.zeros((1, 4)))
    ws = np.full((1, 2), 1e-3)
    cases = [(u, w, out, 2, (1, -1, Fr(1, 2))),
             (small, ws, af.tanh(small, ws) if fn == "tanh" else af.sech2(small, ws), 0, (0,))]
    with mp.workdps(40):
        for u, w, out, k_extra, signs in cases:
            _smooth_check(g, u, w, out, phi, k_extra, signs)


def _smooth_check(g, u, w, out, phi, k_extra, signs):
    """Every member of u (offsets d, remainder signs) maps into the form out (40-digit values)."""
    m = u.c.shape[0]
    for d in _offsets(g, m, w, k_extra):
        for sgn in signs:
            x = _members(u, w, d, np.full(u.c.shape, sgn, dtype=object))
            for idx in np.ndindex(*u.c.shape):
                val = phi(mp.mpf(x[idx].numerator) / x[idx].denominator)
                lin = mp.mpf(float(out.c[idx])) + mp.fsum(mp.mpf(float(gi)) * mp.mpf(di.numerator) / di.denominator
                                                        for gi, di in zip(out.g[idx], d[idx[0]], strict=True))
                assert abs(val - lin) <= mp.mpf(float(out.e[idx])), (idx, sgn)


def test_add_defaults_to_the_plain_sum():
    g = np.random.default_rng(13)
    u, v = _rand_aff(g, 2, 2, (), 1.0), _rand_aff(g, 2, 2, (), 1.0)
    w = np.full((2, 2), 0.1)
    s, ref = af.add(u, v, w), af.add(u, v, w, 1.0, 1.0)
    assert np.array_equal(s.c, ref.c) and np.array_equal(s.g, ref.g) and np.array_equal(s.e, ref.e)


def test_remainders_are_the_documented_ones_plus_round_off():
    g = np.random.default_rng(6)
    m, n = 4, 3
    w = g.uniform(0.05, 0.5, (m, n))
    u, v = _rand_aff(g, m, n, (), 2.0), _rand_aff(g, m, n, (), 1.0)
    su, sv = np.sum(np.abs(u.g) * w, -1), np.sum(np.abs(v.g) * w, -1)
    docs = {
        "mul": (af.mul(u, v, w), np.abs(u.c) * v.e + np.abs(v.c) * u.e + (su + u.e) * (sv + v.e)),
        "square": (af.square(u, w), 2 * np.abs(u.c) * u.e + 0.5 * (su + u.e) ** 2),
        "add": (af.add(u, v, w, 2.0, -3.0), 2 * u.e + 3 * v.e),
    }
    for name, (got, doc) in docs.items():
        assert np.all(got.e >= doc), name
        assert np.all(got.e <= doc * (1 + 1e-12) + 1e-13 * (np.abs(got.c) + 10)), name
    sq = af.square(u, w)  # the product remainder is split evenly: c holds its midpoint
    np.testing.assert_allclose(sq.c, u.c ** 2 + 0.5 * (su + u.e) ** 2, rtol=1e-12)
    np.testing.assert_allclose(sq.g, 2 * u.c[:, None] * u.g, rtol=1e-14)


# ---------------------------------------------------------------- through the network
def _net(seed, n=2, widths=(5, 4), p=3, scale=1.5, eps=0.2):
    g = np.random.default_rng(seed)
    dims = (n, *widths, p)
    Ws = tuple(g.standard_normal((dims[k + 1], dims[k])) * scale for k in range(len(dims) - 1))
    bs = tuple(g.standard_normal(dims[k + 1]) for k in range(len(dims) - 1))
    return NetworkArrays(Ws, bs, eps)


def _phi_jac(net, X):
    a = X
    J = np.broadcast_to(np.eye(X.shape[1]), (X.shape[0],) + (X.shape[1],) * 2)
    for k, (W, b) in enumerate(zip(net.Ws, net.bs, strict=True)):
        z, Jz = a @ W.T + b, np.einsum("oi,min->mon", W, J)
        if k == len(net.Ws) - 1:
            return z, Jz
        a = np.tanh(z)
        J = (1 - a * a)[..., None] * Jz


def _lin_err(u, k, X, z, vals):
    """max over the samples X of |vals - (c + g . d)| - e for box k (<= 0 when the form holds)."""
    d = X - z[k]
    lin = u.c[k][None] + np.einsum("...n,mn->m...", u.g[k], d)
    return np.max(np.abs(vals - lin) - u.e[k][None])


def test_network_forms_hold_and_are_first_order_exact():
    rng = np.random.default_rng(7)
    for seed, scale in ((0, 1.5), (1, 3.0)):
        net = _net(seed, scale=scale)
        z = rng.uniform(-1, 1, (4, 2))
        for half in (0.4, 1e-3):
            w = np.full((4, 2), half)
            phi, J = af.network(net, z, w)
            V, G = af.value_and_grad(net, z, w)
            for k in range(4):
                X = np.vstack([rng.uniform(z[k] - w[k], z[k] + w[k], (2000, 2)),
                               z[k] + np.array(list(product((-1, 1), repeat=2))) * w[k]])
                p, Jx = _phi_jac(net, X)
                tol = 1e-10
                assert _lin_err(phi, k, X, z, p) <= tol and _lin_err(J, k, X, z, Jx) <= tol
                assert _lin_err(V, k, X, z, net.value(X)) <= tol and _lin_err(G, k, X, z, net.grad(X)) <= tol
            # the coefficients are the exact derivatives at the centre; the remainders are O(w^2)
            p0, J0 = _phi_jac(net, z)
            np.testing.assert_allclose(phi.c, p0, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(phi.g, J0, rtol=1e-12, atol=1e-12)
            if half < 0.1:  # V.c carries the midpoints of the square remainders, O(w^2)
                mid = 0.5 * (np.sum(np.einsum("mpn,mn->mp", np.abs(J0), w) ** 2, 1) + net.eps * np.sum(w * w, 1))
                assert np.all(V.c >= net.value(z) - 1e-9) and np.all(V.c <= net.value(z) + 1.1 * mid + 1e-9)
                np.testing.assert_allclose(V.g, net.grad(z), rtol=0, atol=1e3 * half ** 2)
        # remainders O(w^2): a tenth of the box width leaves about a hundredth of the remainder
        e1 = [u.e for u in af.value_and_grad(net, z, np.full((4, 2), 1e-3))]
        e2 = [u.e for u in af.value_and_grad(net, z, np.full((4, 2), 1e-4))]
        assert all(np.all(a > 60 * b) for a, b in zip(e1, e2, strict=True))


def test_value_bounds_are_tight_on_small_boxes_and_keep_the_natural_floor():
    rng = np.random.default_rng(8)
    net = _net(2, scale=2.0)
    z = rng.uniform(-1, 1, (6, 2))
    w = np.full((6, 2), 1e-4)
    lo, hi = af.value_bounds(net, z - w, z + w)
    vz, gz = net.value(z), net.grad(z)
    excess = np.sum(np.abs(gz) * w, 1)
    assert np.all(lo <= vz - 0.98 * excess) and np.all(hi >= vz + 0.98 * excess)
    assert np.all(hi - lo <= 2.05 * excess + 1e-12)
    # r == 0 (a zero last layer): V = eps |x|^2 exactly; on a far box the natural floor eps |x|_min^2 is the bound
    Ws = net.Ws[:-1] + (np.zeros_like(net.Ws[-1]),)
    flat = NetworkArrays(Ws, net.bs, 0.7)
    pts = np.array([[2.0, -3.0], [0.5, 0.25]])
    blo, bhi = af.value_bounds(flat, pts, pts)
    for k in range(2):
        exact = _fr(0.7) * sum(_fr(t) ** 2 for t in pts[k])
        assert _fr(blo[k]) <= exact <= _fr(bhi[k])
        assert exact - _fr(blo[k]) <= Fr(1e-12) * exact and _fr(bhi[k]) - exact <= Fr(1e-12) * exact
    lo2, hi2 = np.array([[2.0, 1.0], [-4.0, -3.0]]), np.array([[3.0, 3.0], [-2.0, 1.0]])
    blo, _ = af.value_bounds(flat, lo2, hi2)
    floor = 0.7 * np.array([2.0**2 + 1.0**2, 2.0**2 + 0.0])
    assert np.all(blo >= floor * (1 - 1e-9)) and np.all(blo <= floor)


# ---------------------------------------------------------------- quadratic forms, exclusion sets, the field
def test_quadratic_and_exclusion_forms_hold_exactly():
    g = np.random.default_rng(9)
    m, n = 3, 3
    z = g.standard_normal((m, n)) * 2
    w = g.uniform(0.01, 0.4, (m, n))
    P = g.standard_normal((n, n))
    P = P @ P.T + np.eye(n)
    centre = np.array([0.3, -0.2, 0.1])
    # a large ball around a box near its centre: s = q - c_E is dominated by c_E, whose rounding e must cover
    zb, wb = centre + g.uniform(-0.1, 0.1, (m, n)), np.full((m, n), 0.01)
    cases = [(af.quadratic_form(P, centre, z, w), P, centre, Fr(0), z, w),
             (af.exclusion_form(Ball(0.8, n, center=centre), z, w), np.eye(n), centre, _fr(0.8) ** 2, z, w),
             (af.exclusion_form(Ball(5.0, n, center=centre), zb, wb), np.eye(n), centre, _fr(5.0) ** 2, zb, wb),
             (af.exclusion_form(QuadraticSublevel(P, 0.5), z, w), P, np.zeros(n), _fr(0.5), z, w),
             (af.exclusion_form(QuadraticSublevel(P, 40.0), zb, wb), P, np.zeros(n), _fr(40.0), zb, wb)]
    # far from the centre on tiny boxes the rounding of y^T P y dominates the remainder: its margin must cover it;
    # a degenerate box at the centre itself: the form of the exact 0 must keep a remainder >= 0
    zf, wf = g.standard_normal((m, n)) * 1e3, np.full((m, n), 1e-7)
    z0, w0 = np.tile(centre, (m, 1)), np.zeros((m, n))
    cases += [(af.quadratic_form(P, centre, zf, wf), P, centre, Fr(0), zf, wf),
              (af.quadratic_form(P, None, zf, wf), P, np.zeros(n), Fr(0), zf, wf),
              (af.quadratic_form(P, centre, z0, w0), P, centre, Fr(0), z0, w0)]
    for form, Q, ctr, cE, zz, ww in cases:
        for d in _offsets(g, m, ww, 5):
            vals = np.empty(m, dtype=object)
            for j in range(m):
                y = [_fr(zz[j, i]) + d[j][i] - _fr(ctr[i]) for i in range(n)]
                vals[j] = sum(y[i] * _fr(Q[i, k]) * y[k] for i in range(n) for k in range(n)) - cE
            _contains(form, vals, d)
        y = zz - ctr
        np.testing.assert_allclose(form.g, 2 * y @ Q, rtol=1e-14)  # the exact gradient at the centre
        np.testing.assert_allclose(form.c, np.einsum("mi,ij,mj->m", y, Q, y) - float(cE), rtol=1e-13)
        doc = np.einsum("mi,ij,mj->m", ww, np.abs(Q), ww)  # d^T Q d over the box, nothing more but round-off
        assert np.all(form.e >= doc) and np.all(form.e <= doc + 1e-12 * (np.abs(form.c) + 1))


def _pendulum():
    return generic(lambda x: ca.vertcat(x[1], -ca.sin(x[0]) - 0.4 * x[1] + 0.3 * x[0] * x[1]), 2, name="af_pend")


def _kinked():
    return generic(lambda x: ca.vertcat(x[1], -x[0] - 0.5 * x[1] - 0.2 * ca.fabs(x[0] - 0.5) + 0.1), 2, name="af_kink")


def test_field_form_holds_and_its_remainder_is_second_order():
    rng = np.random.default_rng(10)
    zero = np.zeros((1, 2))  # a point box at the equilibrium: f(0) = 0 exactly, the remainder must stay >= 0
    for system in (_pendulum(), _kinked()):
        f0 = af.field(system, zero, zero, zero, zero)
        assert np.all(f0.e >= 0.0) and np.all(np.abs(f0.c) <= f0.e)
    for system, order in ((_pendulum(), 2), (_kinked(), 1)):
        z = rng.uniform(-1, 1, (5, 2))
        z[0] = [0.5 + 1e-3, 0.2]  # a box across the kink of |x_0 - 0.5|
        for half in (0.2, 0.02):
            w = np.full((5, 2), half)
            f = af.field(system, z - w, z + w, z, w)
            np.testing.assert_allclose(f.c, system.f(z), rtol=1e-14, atol=1e-15)
            np.testing.assert_allclose(f.g, system.jacobian(z), rtol=1e-14, atol=1e-15)
            for k in range(5):
                X = np.vstack([rng.uniform(z[k] - w[k], z[k] + w[k], (2000, 2)),
                               z[k] + np.array(list(product((-1, 1), repeat=2))) * w[k]])
                assert _lin_err(f, k, X, z, system.f(X)) <= 1e-12
            if order == 2:  # |D2f| w w / 2: for the pendulum |d2 f_1| <= 1 + 2 * 0.3, so e <= 0.8 * n^2 w^2 / 2 + ...
                assert np.all(f.e[:, 1] <= 0.5 * (1.0 * half ** 2 + 2 * 0.3 * half ** 2) * 1.01 + 1e-14)
                assert np.all(f.e[:, 0] <= 1e-14)
            else:  # mean value with the Clarke Jacobian: the kink box carries |Df_box - Df(z)| w, the others ~0
                assert f.e[0, 1] >= 0.2 * half and np.all(f.e[1:, 1][np.abs(z[1:, 0] - 0.5) > half] <= 1e-14)


# ---------------------------------------------------------------- the Lie bound
def _vdot_grad(net, system, X, h=1e-6):
    def vd(Y):
        return np.einsum("mi,mi->m", net.grad(Y), system.f(Y))
    g = np.stack([(vd(X + h * e) - vd(X - h * e)) / (2 * h) for e in np.eye(X.shape[1])], 1)
    return vd(X), g


def test_lie_upper_meets_the_first_order_excess_on_small_boxes():
    rng = np.random.default_rng(11)
    system = _pendulum()
    net = _net(3, scale=2.0)
    z = rng.uniform(-0.8, 0.8, (8, 2))
    w = np.full((8, 2), 1e-4)
    up = af.lie_upper(net, system, z - w, z + w)
    vc, gc = _vdot_grad(net, system, z)
    excess = np.sum(np.abs(gc) * w, 1)
    assert np.all(up >= vc + 0.98 * excess)
    assert np.all(up <= vc + 1.02 * excess + 1e-9)


@pytest.mark.parametrize("exclude", ["ball", "ellipsoid"])
def test_multiplier_lie_bound_covers_the_part_to_prove_and_helps(exclude):
    rng = np.random.default_rng(12)
    system = _pendulum()
    net = _net(6, widths=(6, 6), scale=0.3)
    d = rng.standard_normal((30, 2))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    shift = np.array([0.02, -0.01]) if exclude == "ball" else np.zeros(2)
    centres = shift + d * 0.3
    E = Ball(0.3, 2, center=shift) if exclude == "ball" else QuadraticSublevel(np.eye(2) / 0.09, 1.0)
    level = float(np.median(net.value(centres)))
    lo, hi = centres - 0.04, centres + 0.04
    plain = af.lie_upper(net, system, lo, hi)
    mult = af.lie_upper(net, system, lo, hi, level=level, exclude=E)
    only_level = af.lie_upper(net, system, lo, hi, level=level)
    assert np.all(mult <= plain) and np.all(only_level <= plain)
    assert np.mean(mult < plain - 1e-6) >= 0.8
    for k in range(30):
        X = np.vstack([rng.uniform(lo[k], hi[k], (3000, 2)), lo[k] + np.array(list(product((0, 1), repeat=2)))
                       * (hi[k] - lo[k])])
        vd = np.einsum("mi,mi->m", net.grad(X), system.f(X))
        keep = (net.value(X) <= level) & ~E.contains(X)
        if keep.any():
            assert vd[keep].max() <= mult[k]
        keep = net.value(X) <= level
        if keep.any():
            assert vd[keep].max() <= only_level[k]


def test_point_box_forms_contain_the_40_digit_values():
    # w = 0: every remainder is round-off only; the forms of V and grad V must still contain the exact values
    from test_neural_bounds_exact import _mp_vgh, _tanh_net

    g = np.random.default_rng(3)
    for seed in range(3):
        net = _tanh_net(seed, widths=(6, 5), scale=1.5)
        z = g.uniform(-1, 1, (6, 2))
        V, G = af.value_and_grad(net, z, np.zeros((6, 2)))
        assert np.all(V.e >= 0.0) and np.all(G.e >= 0.0)
        with mp.workdps(40):
            for k in range(6):
                v, gr, _ = _mp_vgh(net, z[k])
                assert abs(v - mp.mpf(V.c[k])) <= mp.mpf(V.e[k])
                assert all(abs(gr[i] - mp.mpf(G.c[k, i])) <= mp.mpf(G.e[k, i]) for i in range(2))


def test_residual_holds_phi0_as_its_whole_enclosure_when_the_last_layers_cancel():
    # phi(x) = tanh(K (tanh(1 + x) - tanh(1 - x))): phi(0) = 0 exactly, but its interval pass sums +-K tanh(1)
    # and comes back K * ulps wide (~4e-9); at x = +-1, +-0.5 the second layer saturates, so the forms of phi carry
    # round-off only (~3e-14).  Taking phi(0) as one end of its enclosure (or its slack as 8 eps |phi0|) shifts r
    # by ~4e-9 and loses the exact r and V = r^2 + eps x^2 (closed forms at 40 digits)
    K, eps = 1e6, 1e-3
    net = NetworkArrays((np.array([[1.0], [-1.0]]), np.array([[K, -K]]), np.array([[1.0]])),
                        (np.array([1.0, 1.0]), np.zeros(1), np.zeros(1)), eps)
    z = np.array([[1.0], [0.5], [-0.5], [-1.0]])
    w = np.zeros_like(z)
    r = af._residual(net, z, w, jacobian=False)[0]
    lo, hi = af.value_bounds(net, z, z)
    with mp.workdps(40):
        for k in range(4):
            x = mp.mpf(float(z[k, 0]))
            rx = mp.tanh(mp.mpf(K) * (mp.tanh(1 + x) - mp.tanh(1 - x)))
            assert abs(rx - mp.mpf(r.c[k, 0])) <= mp.mpf(r.e[k, 0])
            v = rx * rx + mp.mpf(eps) * x * x
            assert mp.mpf(lo[k]) <= v <= mp.mpf(hi[k])


@pytest.mark.parametrize("terms", ["level", "exclude", "both"])
def test_multiplier_lie_bound_is_sound_for_any_fixed_multiplier(monkeypatch, terms):
    # any l >= 0 gives a sound bound sup(Vdot + l s) (s >= 0 on the part to prove); here the box is centred at the
    # origin, where V = grad V = f = 0: Vdot(0) = 0 exactly and 0 lies in the part to prove (V(0) = 0 <= level,
    # the ball E leaves out the origin).  The remainders e of the terms (O(w^2), V's ~ V.c here) must be added:
    # subtracting l e takes the bound below 0 for l >= 10
    system = _pendulum()
    net = _net(6, widths=(6, 6), scale=0.3)
    z = np.zeros((1, 2))
    for half in (0.1, 0.01):
        w = np.full((1, 2), half)
        level = float(af.value_and_grad(net, z, w, grad=False)[0].c[0]) if terms != "exclude" else None
        E = Ball(half / 2, 2, center=np.array([half / 1.5, 0.0])) if terms != "level" else None
        assert level is None or level >= 0.0
        assert E is None or not E.contains(z)[0]
        for lam in (1.0, 10.0, 100.0):
            monkeypatch.setattr(af, "multiplier_candidates",
                                lambda a, bs, w, lam=lam: [[np.full(a.shape[0], lam) for _ in bs]])
            assert af.lie_upper(net, system, z - w, z + w, level=level, exclude=E)[0] >= 0.0
