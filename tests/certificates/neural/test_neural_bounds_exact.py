"""Sharp references for the interval bounds of the neural V (`bounds.py`, issue #20's mutation gate).

Every enclosure is checked both ways: it contains the truth (exact rational interval arithmetic for linear
layers, 40-digit mpmath point values, dense samples over adversarial boxes: wide, saturated, cancelling), and it
is as tight as the module promises (the natural extension widened by round-off only, the mean-value forms, the
closed-form least-squares multipliers).
"""

from fractions import Fraction as Fr
from itertools import product

import casadi as ca
import mpmath as mp
import numpy as np
import pytest

from certroa.certificates.neural import bounds as nb
from certroa.certificates.neural.network import NetworkArrays
from certroa.regions import Ball, QuadraticSublevel
from certroa.systems import generic
from certroa.systems.interval import Interval

REL = 1e-12  # tightness: a bound may exceed the exact natural extension by round-off margins only


# ---------------------------------------------------------------- exact rational intervals (the reference)
def _fr(v):
    return Fr(float(v))


class FI:
    """Exact rational interval [lo, hi]."""

    def __init__(self, lo, hi=None):
        self.lo, self.hi = Fr(lo), Fr(lo if hi is None else hi)

    def __add__(self, o):
        o = o if isinstance(o, FI) else FI(o)
        return FI(self.lo + o.lo, self.hi + o.hi)

    def __sub__(self, o):
        o = o if isinstance(o, FI) else FI(o)
        return FI(self.lo - o.hi, self.hi - o.lo)

    def __mul__(self, o):
        o = o if isinstance(o, FI) else FI(o)
        p = [self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi]
        return FI(min(p), max(p))

    def sq(self):
        a, b = self.lo * self.lo, self.hi * self.hi
        lo = Fr(0) if self.lo <= 0 <= self.hi else min(a, b)
        return FI(lo, max(a, b))


def _encloses(lo, hi, ref: FI, rel=REL, scale=None):
    """lo <= ref.lo, ref.hi <= hi (exactly), and neither end further out than rel * scale."""
    s = Fr(scale) if scale is not None else max(abs(ref.lo), abs(ref.hi), Fr(1))
    ok_in = _fr(lo) <= ref.lo and ref.hi <= _fr(hi)
    ok_tight = ref.lo - _fr(lo) <= Fr(rel) * s and _fr(hi) - ref.hi <= Fr(rel) * s
    return ok_in, ok_tight


def _check(iv_lo, iv_hi, refs, rel=REL, scales=None):
    iv_lo, iv_hi = np.asarray(iv_lo).ravel(), np.asarray(iv_hi).ravel()
    refs = list(np.asarray(refs, dtype=object).ravel())
    for k, ref in enumerate(refs):
        ok_in, ok_tight = _encloses(iv_lo[k], iv_hi[k], ref, rel, None if scales is None else scales[k])
        assert ok_in, f"entry {k}: [{iv_lo[k]!r}, {iv_hi[k]!r}] misses the exact [{float(ref.lo)}, {float(ref.hi)}]"
        assert ok_tight, f"entry {k}: [{iv_lo[k]!r}, {iv_hi[k]!r}] is loose around [{float(ref.lo)}, {float(ref.hi)}]"


# ---------------------------------------------------------------- networks and a float64 forward-mode reference
def _linear_net(seed, n=3, p=4, eps=0.3, scale=3.0):
    """One linear layer phi = W x + b: V = |W x|^2 + eps |x|^2, every enclosure computable exactly."""
    g = np.random.default_rng(seed)
    W = g.standard_normal((p, n)) * scale
    W[0] = 0.0  # a zero row: exact zeros must stay enclosed (the tiny absolute margins)
    return NetworkArrays((W,), (g.standard_normal(p) * 5.0,), eps)


def _tanh_net(seed, n=2, widths=(5, 4), p=3, scale=1.5, bias=1.0, eps=0.2):
    g = np.random.default_rng(seed)
    dims = (n, *widths, p)
    Ws = tuple(g.standard_normal((dims[k + 1], dims[k])) * scale for k in range(len(dims) - 1))
    bs = tuple(g.standard_normal(dims[k + 1]) * bias for k in range(len(dims) - 1))
    return NetworkArrays(Ws, bs, eps)


def _ref_forward(net, X):
    """float64 phi `(m, p)`, Dphi `(m, p, n)`, D2phi `(m, p, n, n)` by forward mode (independent of bounds.py)."""
    m, n = X.shape
    a, J, H = X, np.broadcast_to(np.eye(n), (m, n, n)), np.zeros((m, n, n, n))
    for k, (W, b) in enumerate(zip(net.Ws, net.bs, strict=True)):
        z, Jz, Hz = a @ W.T + b, np.einsum("oi,min->mon", W, J), np.einsum("oi,minl->monl", W, H)
        if k == len(net.Ws) - 1:
            return z, Jz, Hz
        a = np.tanh(z)
        s1, s2 = 1 - a * a, -2 * a * (1 - a * a)
        J = s1[..., None] * Jz
        H = s2[..., None, None] * np.einsum("mon,mol->monl", Jz, Jz) + s1[..., None, None] * Hz
    raise AssertionError


def _ref_vgh(net, X):
    phi, J, H = _ref_forward(net, X)
    r = phi - _ref_forward(net, np.zeros((1, X.shape[1])))[0]
    n = X.shape[1]
    v = np.sum(r * r, 1) + net.eps * np.sum(X * X, 1)
    g = 2 * np.einsum("mpn,mp->mn", J, r) + 2 * net.eps * X
    h = 2 * (np.einsum("mpi,mpj->mij", J, J) + np.einsum("mp,mpij->mij", r, H) + net.eps * np.eye(n))
    return v, g, h


def _mp_vgh(net, x, dps=40):
    """V, grad V, Hess V at one point in `dps`-digit arithmetic (the network's float64 weights taken exactly)."""
    with mp.workdps(dps):
        n = len(x)

        def fwd(xv):
            a = [mp.mpf(float(t)) for t in xv]
            J = [[mp.mpf(int(i == j)) for j in range(n)] for i in range(n)]
            H = [[[mp.mpf(0)] * n for _ in range(n)] for _ in range(n)]
            for k, (W, b) in enumerate(zip(net.Ws, net.bs, strict=True)):
                W = [[mp.mpf(float(w)) for w in row] for row in W]
                z = [mp.fsum(W[o][i] * a[i] for i in range(len(a))) + mp.mpf(float(b[o])) for o in range(len(W))]
                Jz = [[mp.fsum(W[o][i] * J[i][j] for i in range(len(a))) for j in range(n)] for o in range(len(W))]
                Hz = [[[mp.fsum(W[o][i] * H[i][j][q] for i in range(len(a))) for q in range(n)] for j in range(n)]
                      for o in range(len(W))]
                if k == len(net.Ws) - 1:
                    return z, Jz, Hz
                a = [mp.tanh(t) for t in z]
                s1 = [1 - t * t for t in a]
                s2 = [-2 * t * (1 - t * t) for t in a]
                J = [[s1[o] * Jz[o][j] for j in range(n)] for o in range(len(z))]
                H = [[[s2[o] * Jz[o][j] * Jz[o][q] + s1[o] * Hz[o][j][q] for q in range(n)] for j in range(n)]
                     for o in range(len(z))]

        phi, J, H = fwd(x)
        phi0 = fwd([0.0] * n)[0]
        r = [phi[p] - phi0[p] for p in range(len(phi))]
        xs = [mp.mpf(float(t)) for t in x]
        eps = mp.mpf(float(net.eps))
        v = mp.fsum(t * t for t in r) + eps * mp.fsum(t * t for t in xs)
        g = [2 * mp.fsum(J[p][i] * r[p] for p in range(len(r))) + 2 * eps * xs[i] for i in range(n)]
        h = [[2 * (mp.fsum(J[p][i] * J[p][j] + r[p] * H[p][i][j] for p in range(len(r))) + eps * (i == j))
              for j in range(n)] for i in range(n)]
        return v, g, h


def _samples(rng, lo, hi, k):
    n = lo.size
    corners = np.array(list(product([0.0, 1.0], repeat=n)))
    return np.vstack([rng.uniform(lo, hi, (k, n)), lo + corners * (hi - lo), 0.5 * (lo + hi)[None]])


def _wide_boxes(rng, m, n, half=(0.2, 1.5)):
    c = rng.uniform(-1.0, 1.0, (m, n))
    w = rng.uniform(*half, (m, n))
    return c - w, c + w


# ---------------------------------------------------------------- _linear and _isum against exact arithmetic
def _exact_linear(W, lo, hi, b=None):
    """Exact range of W x (+ b) over the box [lo, hi] along axis 1 (rational), any trailing shape."""
    m, k = lo.shape[:2]
    tail = lo.shape[2:]
    out = np.empty((m, W.shape[0]) + tail, dtype=object)
    for idx in np.ndindex(*((m, W.shape[0]) + tail)):
        mm, o, t = idx[0], idx[1], idx[2:]
        acc = FI(_fr(b[o])) if b is not None else FI(0)
        for i in range(k):
            acc = acc + FI(_fr(lo[(mm, i) + t]), _fr(hi[(mm, i) + t])) * FI(_fr(W[o, i]))
        out[idx] = acc
    return out


def test_linear_encloses_the_exact_range_tightly():
    g = np.random.default_rng(0)
    W = g.standard_normal((4, 3)) * np.array([1e-3, 1.0, 1e3])  # mixed magnitudes: cancellation in the dot products
    W[1] = 0.0
    b = np.array([0.0, 0.0, 7.25, -3.0])
    for shape in ((3, 3), (2, 3, 2)):
        mid = g.standard_normal(shape)
        rad = np.abs(g.standard_normal(shape))
        mid[0, 0] = 0.0  # intervals centred at 0 (|mid| < rad)
        lo, hi = mid - rad, mid + rad
        lo[1], hi[1] = 0.0, 0.0  # an exact zero input
        for bias in (None, b):
            if bias is not None and len(shape) > 2:
                bias = b  # the bias broadcasts over trailing axes (`(m, in, ...)` as documented)
            got = nb._linear(W, Interval(lo, hi), bias)
            ref = _exact_linear(W, lo, hi, bias)
            scale = [max(abs(r.lo), abs(r.hi)) + 1 for r in ref.ravel()]
            _check(got.lo, got.hi, ref, rel=1e-13, scales=scale)


def test_linear_unit_case_is_exact_where_float_is():
    # W = [1, 1], x in [-1, 1]^2: the exact range [-2, 2] is representable; any shrunk margin cuts it
    got = nb._linear(np.array([[1.0, 1.0]]), Interval(-np.ones((1, 2)), np.ones((1, 2))))
    assert got.lo[0, 0] <= -2.0 and got.hi[0, 0] >= 2.0
    assert got.hi[0, 0] - 2.0 < 1e-14 and -2.0 - got.lo[0, 0] < 1e-14
    # a zero map of a zero input: [0, 0] must stay enclosed (the absolute round-off margin must be >= 0)
    z = nb._linear(np.zeros((2, 3)), Interval(np.zeros((1, 3))), np.zeros(2))
    assert np.all(z.lo <= 0.0) and np.all(z.hi >= 0.0)


def test_isum_encloses_cancelling_sums_exactly():
    # [1e16, -1, -1e16] sums to 0 in float64 (exactly -1); [1e16, 1, -1e16] to 0 (exactly 1); zeros to 0
    rows = np.array([[1e16, -1.0, -1e16], [1e16, 1.0, -1e16], [0.0, 0.0, 0.0], [1e-3, 2e-3, -5e-4]])
    for lo, hi in ((rows, rows), (rows - 0.25, rows + 0.5)):
        got = nb._isum(Interval(lo, hi), 1)
        for k in range(rows.shape[0]):
            ref = FI(sum(_fr(v) for v in lo[k]), sum(_fr(v) for v in hi[k]))
            mag = sum(abs(_fr(v)) for v in np.concatenate([lo[k], hi[k]]))
            ok_in, ok_tight = _encloses(got.lo[k], got.hi[k], ref, rel=1e-14, scale=mag + Fr(1, 10**280))
            assert ok_in and ok_tight, (k, got.lo[k], got.hi[k])
    # a sum along axis 0 of a 2-D array: each column's margin from its own magnitude only
    X = np.array([[1e12, 1.0], [-1e12, 2.0]])
    got = nb._isum(Interval(X), 0)
    assert got.lo[1] <= 3.0 <= got.hi[1] and got.hi[1] - got.lo[1] < 1e-13


# ---------------------------------------------------------------- enclose on a linear layer: exact natural extension
def _exact_enclosure(net, lo, hi):
    """Exact rational natural extension of V and grad V for a one-layer (linear) net over one box."""
    (W,), (b,) = net.Ws, net.bs
    n, p = W.shape[1], W.shape[0]
    x = [FI(_fr(lo[i]), _fr(hi[i])) for i in range(n)]
    r = []
    for o in range(p):
        acc = FI(_fr(b[o]))
        for i in range(n):
            acc = acc + x[i] * FI(_fr(W[o, i]))
        r.append(acc - FI(_fr(b[o])))  # phi(0) = b
    eps = _fr(net.eps)
    v = FI(0)
    for t in r:
        v = v + t.sq()
    xx = FI(0)
    for t in x:
        xx = xx + t.sq()
    v = v + xx * FI(eps)
    grad = []
    for i in range(n):
        acc = FI(0)
        for o in range(p):
            acc = acc + r[o] * FI(_fr(W[o, i]))
        grad.append((acc + x[i] * FI(eps)) * FI(2))
    return v, grad


def test_enclose_equals_the_exact_natural_extension_on_linear_layers():
    rng = np.random.default_rng(1)
    for seed in range(3):
        net = _linear_net(seed)
        lo, hi = _wide_boxes(rng, 3, 3)
        lo[2], hi[2] = lo[2], lo[2]  # a degenerate box among them
        enc = nb.enclose(net, lo.tolist(), hi.tolist())  # plain lists are accepted
        for k in range(3):
            v, grad = _exact_enclosure(net, lo[k], hi[k])
            scale = [max(abs(v.lo), abs(v.hi)) + 1]
            _check(enc.v.lo[k:k + 1], enc.v.hi[k:k + 1], [v], rel=1e-13, scales=scale)
            gs = [max(abs(t.lo), abs(t.hi)) + scale[0] for t in grad]
            _check(enc.grad.lo[k], enc.grad.hi[k], grad, rel=1e-13, scales=gs)
        assert enc.hess.lo.shape == (3, 3, 3)  # (its values need a hidden layer: D2phi of a linear layer is None)


def test_value_interval_on_linear_layers_is_the_tighter_of_natural_and_mean_value():
    rng = np.random.default_rng(2)
    net = _linear_net(5, eps=0.05)
    for half in ((0.5, 1.0), (1e-4, 2e-4)):
        lo, hi = _wide_boxes(rng, 4, 3, half)
        iv = nb.value_interval(net, lo, hi)
        c, w = 0.5 * (lo + hi), 0.5 * (hi - lo)
        vc, gc = net.value(c), net.grad(c)
        for k in range(4):
            vs = [_fr(net.value(x[None])[0]) for x in _samples(rng, lo[k], hi[k], 200)]
            assert _fr(iv.lo[k]) <= min(vs) and max(vs) <= _fr(iv.hi[k])
            v_nat, grad = _exact_enclosure(net, lo[k], hi[k])
            g_sup = sum(max(abs(t.lo), abs(t.hi)) * _fr(wi) for t, wi in zip(grad, w[k], strict=True))
            ref_lo = max(v_nat.lo, _fr(vc[k]) - g_sup)  # the promised intersection
            ref_hi = min(v_nat.hi, _fr(vc[k]) + g_sup)
            tol = Fr(1e-12) * (abs(ref_hi) + 1)
            assert ref_lo - _fr(iv.lo[k]) <= tol and _fr(iv.hi[k]) - ref_hi <= tol
        if half[0] < 1e-3:  # on small boxes the mean-value form is the active side: width ~ 2 |grad V| . w
            width = iv.hi - iv.lo
            assert np.all(width <= 2.05 * np.sum(np.abs(gc) * w, 1) + 1e-12)


# ---------------------------------------------------------------- forward / enclose on tanh nets: samples and mpmath
def test_enclose_contains_every_derivative_on_wide_saturated_boxes():
    # wide boxes with a large eps (the eps |x|^2 terms must use the whole box), and small ones, where the J^T J and
    # s1 D2z terms are not swamped by the r D2phi term's width (a one-ended J or s1 misses there)
    rng = np.random.default_rng(3)
    for seed, scale, eps, half in ((0, 1.5, 0.8, (0.2, 1.5)), (1, 4.0, 0.8, (0.2, 1.5)), (2, 1.0, 0.1, (0.01, 0.05))):
        net = _tanh_net(seed, scale=scale, eps=eps)
        lo, hi = _wide_boxes(rng, 6, 2, half)
        phi, J, H = nb.forward(net, lo, hi)
        enc = nb.enclose(net, lo, hi)
        for k in range(6):
            X = _samples(rng, lo[k], hi[k], 3000)
            rp, rJ, rH = _ref_forward(net, X)
            v, gr, h = _ref_vgh(net, X)
            tol = 1e-9
            for got, ref in ((phi, rp), (J, rJ), (H, rH), (enc.v, v), (enc.grad, gr), (enc.hess, h)):
                assert np.all(got.lo[k] <= ref.min(0) + tol) and np.all(ref.max(0) - tol <= got.hi[k])


def test_forward_meets_the_mean_value_form_on_small_boxes():
    # half-width 1e-5: each layer's z lies within z(x_c) +- |Dz| w, so phi's enclosure width is ~ 2 |Dphi| w
    rng = np.random.default_rng(4)
    net = _tanh_net(2, widths=(6, 6, 5), scale=2.0)
    c = rng.uniform(-1, 1, (5, 2))
    w = np.full((5, 2), 1e-5)
    phi, J, _ = nb.forward(net, c - w, c + w, second=False)
    _, Jc, _ = _ref_forward(net, c)
    width = phi.hi - phi.lo
    assert np.all(width <= 2.02 * np.einsum("mpn,mn->mp", np.abs(Jc), w) + 1e-11)
    assert np.all(J.hi - J.lo <= 1e-2 * (np.abs(Jc) + 1))


def test_point_boxes_enclose_the_40_digit_values_tightly():
    # the cancel net: layer-1 pre-activations vanish at x*, so phi(x*) is computed from small numbers while
    # phi(0) carries the full round-off margin of large ones; r = phi(x*) - phi(0) must keep phi(0)'s whole width
    g = np.random.default_rng(7)
    net = _tanh_net(4, widths=(6, 5), p=4, scale=2.0, bias=3.0)
    xs = np.array([0.31, -0.47])
    Ws, bs = list(net.Ws), list(net.bs)
    bs[0] = -(Ws[0] @ xs)
    bs[1] = g.standard_normal(5) * 6.0
    cancel = NetworkArrays(tuple(Ws), tuple(bs), net.eps)
    pts = np.vstack([xs, [0.0, 0.0], g.uniform(-1, 1, (3, 2))])
    for nt in (net, cancel):
        enc = nb.enclose(nt, pts, pts)
        for k, x in enumerate(pts):
            v, gr, h = _mp_vgh(nt, x)
            with mp.workdps(40):
                assert mp.mpf(enc.v.lo[k]) <= v <= mp.mpf(enc.v.hi[k])
                for i in range(2):
                    assert mp.mpf(enc.grad.lo[k, i]) <= gr[i] <= mp.mpf(enc.grad.hi[k, i])
                    for j in range(2):
                        assert mp.mpf(enc.hess.lo[k, i, j]) <= h[i][j] <= mp.mpf(enc.hess.hi[k, i, j])
        assert np.all(enc.v.hi - enc.v.lo <= 1e-12 * (1 + np.abs(enc.v.hi)))
        assert np.all(enc.hess.hi - enc.hess.lo <= 1e-11 * (1 + np.abs(enc.hess.hi)))


def test_first_order_enclosure_has_no_hessian_and_serves_lie_upper(cases):
    net = _tanh_net(0)
    lo, hi = np.array([[0.1, -0.2]]), np.array([[0.15, -0.1]])
    enc = nb.enclose(net, lo, hi, second=False)
    assert enc.hess is None
    system = _pendulum()
    assert np.array_equal(nb.lie_upper(net, system, lo, hi, enc), nb.lie_upper(net, system, lo, hi))


# ---------------------------------------------------------------- tanh'', spectral and vector norms
def _q_range(t1, t2):
    """Exact-to-40-digits range of q(t) = 2 t^3 - 2 t over [t1, t2]."""
    with mp.workdps(40):
        q = lambda t: 2 * t**3 - 2 * t  # noqa: E731
        pts = [mp.mpf(float(t1)), mp.mpf(float(t2))]
        crit = 1 / mp.sqrt(3)
        pts += [s * crit for s in (-1, 1) if pts[0] <= s * crit <= pts[1]]
        vals = [q(t) for t in pts]
        return min(vals), max(vals)


def test_tanh_dd_is_the_exact_range_up_to_round_off():
    g = np.random.default_rng(5)
    tc = 1 / np.sqrt(3)
    ends = [(-1.0, 1.0), (-0.2, 0.3), (0.6, 0.95), (-0.95, -0.6), (tc - 0.3, tc + 0.01), (-tc - 0.01, -tc + 0.2),
            (tc + 2e-9, 0.99), (-0.99, -tc - 2e-9), (tc + 5e-10, 0.7), (-0.7, -tc - 5e-10), (0.0, 0.0), (0.9, 1.0)]
    ends += [tuple(sorted(g.uniform(-1, 1, 2))) for _ in range(30)]
    lo, hi = np.array([e[0] for e in ends]), np.array([e[1] for e in ends])
    got = nb.tanh_dd(Interval(lo, hi))
    with mp.workdps(40):
        for k in range(len(ends)):
            qlo, qhi = _q_range(lo[k], hi[k])
            assert mp.mpf(got.lo[k]) <= qlo and qhi <= mp.mpf(got.hi[k]), ends[k]
            assert qlo - mp.mpf(got.lo[k]) <= 2e-12 and mp.mpf(got.hi[k]) - qhi <= 2e-12, ends[k]


def _mp_norm2(A):
    with mp.workdps(40):
        M = mp.matrix([[mp.mpf(float(v)) for v in row] for row in A])
        return max(mp.svd_r(M, compute_uv=False))


def test_spectral_sup_bounds_every_member_and_is_the_promised_minimum():
    g = np.random.default_rng(6)
    mats = []
    for n in (2, 4):
        mid = g.standard_normal((n, n)) * 3
        mats.append((mid, mid))                                     # point matrix
        mats.append((mid - 1e-3, mid + 1e-3))                       # narrow: ||mid|| + ||rad|| is the smaller
        r = np.abs(g.standard_normal((n, n)))
        mats.append((-r, r))                                        # centred at 0: || |A| || is the smaller
        u = g.standard_normal(n)
        mats.append((np.outer(u, u), np.outer(u, u)))              # rank one: the Frobenius cap is exact
        mats.append((np.outer(u, -u) - 0.5, np.outer(u, -u) + 0.25))
    by_n = {}
    for lo, hi in mats:
        by_n.setdefault(lo.shape[0], []).append((lo, hi))
    for group in by_n.values():  # one batch per size: each matrix's bound from its own entries only
        group.append((np.full_like(group[0][0], 1e6), np.full_like(group[0][0], 2e6)))
        sups = nb.spectral_sup(Interval(np.stack([p[0] for p in group]), np.stack([p[1] for p in group])))
        for (lo, hi), got in zip(group, sups, strict=True):
            n = lo.shape[0]
            members = [lo, hi, 0.5 * (lo + hi)] + [g.uniform(lo, hi) for _ in range(6)]
            members += [np.where(g.random((n, n)) < 0.5, lo, hi) for _ in range(6)]
            assert all(mp.mpf(got) >= _mp_norm2(A) for A in members)
            mid, rad = 0.5 * (lo + hi), 0.5 * (hi - lo)
            promised = min(_mp_norm2(np.maximum(np.abs(lo), np.abs(hi))), _mp_norm2(mid) + _mp_norm2(rad))
            assert mp.mpf(got) <= promised * (1 + 1e-11)


def test_vec_norm_sup_is_the_norm_of_the_magnitudes():
    lo = np.array([[-3.0, 1e-200, 0.5], [0.0, 0.0, 0.0], [-1e150, 2e150, -3e150]])
    hi = np.array([[2.0, 2e-200, 4.0], [0.0, 0.0, 0.0], [1e150, 3e150, -2e150]])
    got = nb.vec_norm_sup(Interval(lo, hi))
    with mp.workdps(40):
        for k in range(3):
            mag = [max(abs(mp.mpf(float(a))), abs(mp.mpf(float(b)))) for a, b in zip(lo[k], hi[k], strict=True)]
            ref = mp.sqrt(mp.fsum(t * t for t in mag))
            assert ref <= mp.mpf(got[k]) <= ref * (1 + 1e-14) + mp.mpf(1e-299)
    assert got[1] > 0.0


# ---------------------------------------------------------------- the Lie bound and its multipliers
def _pendulum():
    return generic(lambda x: ca.vertcat(x[1], -ca.sin(x[0]) - 0.4 * x[1] + 0.3 * x[0] * x[1]), 2, name="bx_pend")


def _vdot_and_grad(net, system, X):
    v, g, h = _ref_vgh(net, X)
    f, Df = system.f(X), system.jacobian(X)
    return np.einsum("mi,mi->m", g, f), np.einsum("mij,mj->mi", h, f) + np.einsum("mji,mj->mi", Df, g)


def test_lie_upper_encloses_and_meets_the_centred_form():
    rng = np.random.default_rng(8)
    system = _pendulum()
    net = _tanh_net(3, scale=2.0)
    lo, hi = _wide_boxes(rng, 5, 2, (0.05, 0.6))
    up = nb.lie_upper(net, system, lo, hi)
    for k in range(5):
        vd, _ = _vdot_and_grad(net, system, _samples(rng, lo[k], hi[k], 4000))
        assert vd.max() <= up[k]
    # small boxes: the centred form Vdot(c) + sum_i sup|d_i Vdot| w_i is active and within a few % of the first-order
    # excess sum_i |d_i Vdot(c)| w_i, which the true maximum reaches up to O(w^2)
    c = rng.uniform(-0.8, 0.8, (8, 2))
    w = np.full((8, 2), 1e-5)
    up = nb.lie_upper(net, system, c - w, c + w)
    vc, gc = _vdot_and_grad(net, system, c)
    excess = np.sum(np.abs(gc) * w, 1)
    assert np.all(up >= vc + 0.98 * excess)
    assert np.all(up <= vc + 1.05 * excess + 1e-10)


def _ls_candidates(a, bs, w):
    """Closed-form least-squares multipliers in exact arithmetic: argmin |w (a + sum_k l_k b_k)|_2, clipped at 0."""
    out = []
    for k in range(len(bs)):
        num = -sum(_fr(wi) ** 2 * _fr(ai) * _fr(bi) for wi, ai, bi in zip(w, a, bs[k], strict=True))
        den = sum(_fr(wi) ** 2 * _fr(bi) ** 2 for wi, bi in zip(w, bs[k], strict=True))
        lam = max(Fr(0), num / den) if den else Fr(0)
        out.append([lam if j == k else Fr(0) for j in range(len(bs))])
    if len(bs) == 2:
        A = [[sum(_fr(wi) ** 2 * _fr(x) * _fr(y) for wi, x, y in zip(w, bs[i], bs[j], strict=True)) for j in (0, 1)]
             for i in (0, 1)]
        r = [-sum(_fr(wi) ** 2 * _fr(ai) * _fr(bi) for wi, ai, bi in zip(w, a, bs[i], strict=True)) for i in (0, 1)]
        det = A[0][0] * A[1][1] - A[0][1] ** 2
        out.append([max(Fr(0), (A[1][1] * r[0] - A[0][1] * r[1]) / det),
                    max(Fr(0), (A[0][0] * r[1] - A[0][1] * r[0]) / det)])
    return out


def test_multiplier_candidates_are_the_least_squares_solutions():
    g = np.random.default_rng(9)
    m, n = 6, 3
    a = g.standard_normal((m, n)) * 4
    b0, b1 = g.standard_normal((m, n)), g.standard_normal((m, n)) * 0.1
    b0[0] = -a[0]          # lambda_0 = 1 exactly
    b0[1] = a[1]           # the unclipped lambda_0 < 0: clipped to 0
    b1[2] = -2.0 * a[2]    # lambda_1 = 1/2
    w = g.uniform(0.01, 2.0, (m, n))
    assert nb.multiplier_candidates(a, [], w) == []
    for bs in ([b0], [b1], [b0, b1]):
        got = nb.multiplier_candidates(a, bs, w)
        assert len(got) == (3 if len(bs) == 2 else 1) and all(len(c) == len(bs) for c in got)
        for k in range(m):
            ref = _ls_candidates(a[k], [b[k] for b in bs], w[k])
            for cand_got, cand_ref in zip(got, ref, strict=True):
                for lam, lr in zip(cand_got, cand_ref, strict=True):
                    assert lam.shape == (m,) and lam[k] >= 0.0
                    assert abs(_fr(lam[k]) - lr) <= Fr(1e-12) * (lr + 1), (bs is not None, k, lam[k], float(lr))
    # a zero term gradient (b = 0) gives lambda = 0, not NaN
    got = nb.multiplier_candidates(a, [np.zeros((m, n))], w)
    assert np.all(got[0][0] == 0.0)


def test_multiplier_upper_is_the_least_candidate_bound():
    g = np.random.default_rng(10)
    m, n = 5, 2
    gc = g.standard_normal(m)
    mid = g.standard_normal((m, n)) * 3
    grad_g = Interval(mid - 0.1, mid + 0.2)
    t1 = (np.abs(g.standard_normal(m)), Interval(-mid - 0.05, -mid + 0.05))  # cancels grad_g: helps
    t2 = (np.abs(g.standard_normal(m)) * 0.1, Interval(0.5 * mid - 0.01, 0.5 * mid + 0.02))
    w = g.uniform(0.05, 0.5, (m, n))
    for terms in ([t1], [t2], [t1, t2]):
        got = nb.multiplier_upper(gc, grad_g, terms, w)
        a = 0.5 * (grad_g.lo + grad_g.hi)
        bs = [0.5 * (t[1].lo + t[1].hi) for t in terms]
        for k in range(m):
            best = None
            for lams in _ls_candidates(a[k], [b[k] for b in bs], w[k]):
                val = _fr(gc[k]) + sum(lam * _fr(t[0][k]) for lam, t in zip(lams, terms, strict=True))
                for i in range(n):
                    gi = FI(_fr(grad_g.lo[k, i]), _fr(grad_g.hi[k, i]))
                    for lam, t in zip(lams, terms, strict=True):
                        gi = gi + FI(_fr(t[1].lo[k, i]), _fr(t[1].hi[k, i])) * FI(lam)
                    val += max(abs(gi.lo), abs(gi.hi)) * _fr(w[k, i])
                best = val if best is None else min(best, val)
            assert best <= _fr(got[k]) <= best + Fr(1e-12) * (abs(best) + 1)


def test_exclusion_terms_are_exact_up_to_round_off():
    g = np.random.default_rng(11)
    z = g.standard_normal((4, 3))
    w = g.uniform(0.01, 0.3, (4, 3))
    lo, hi = z - w, z + w
    centre = np.array([0.2, -0.1, 0.05])
    ball = Ball(0.7, 3, center=centre)
    s_hi, grad = nb._exclusion_term(ball, z, w, lo, hi)
    for k in range(4):
        q = sum((_fr(z[k, i]) - _fr(centre[i])) ** 2 for i in range(3)) - _fr(0.7) ** 2
        assert q <= _fr(s_hi[k]) <= q + Fr(1e-14) * (abs(q) + 1)
        ref = [FI(2 * (_fr(lo[k, i]) - _fr(centre[i])), 2 * (_fr(hi[k, i]) - _fr(centre[i]))) for i in range(3)]
        _check(grad.lo[k], grad.hi[k], ref, rel=1e-14)
    P = g.standard_normal((3, 3))
    P = P @ P.T + np.eye(3)
    E = QuadraticSublevel(P, 0.3)
    s_hi, grad = nb._exclusion_term(E, z, w, lo, hi)
    for k in range(4):
        q = sum(_fr(z[k, i]) * _fr(P[i, j]) * _fr(z[k, j]) for i in range(3) for j in range(3)) - _fr(0.3)
        assert q <= _fr(s_hi[k]) <= q + Fr(1e-13) * (abs(q) + 1)
        ref = _exact_linear(2.0 * P, lo[k:k + 1], hi[k:k + 1])[0]
        _check(grad.lo[k], grad.hi[k], ref, rel=1e-13, scales=[max(abs(r.lo), abs(r.hi)) + 1 for r in ref])


@pytest.mark.parametrize("exclude,scale,half,helps", [("ball", 0.3, 0.04, 0.8), ("ellipsoid", 0.3, 0.04, 0.8),
                                                       (None, 1.0, 0.02, 0.1)])
def test_multiplier_lie_bound_covers_the_part_to_prove_and_helps(exclude, scale, half, helps):
    # boxes straddling {V = c} and the boundary of E: the bound may drop below the box maximum of Vdot, never below
    # its maximum over box ∩ {V <= c} \ E; on many such boxes it is strictly smaller than the plain bound
    rng = np.random.default_rng(12)
    system = _pendulum()
    net = _tanh_net(6, widths=(6, 6), scale=scale)
    d = rng.standard_normal((30, 2))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    shift = np.array([0.02, -0.01])
    centres = shift + d * 0.3
    E = {"ball": Ball(0.3, 2, center=shift), "ellipsoid": QuadraticSublevel(np.eye(2) / 0.09, 1.0), None: None}[exclude]
    if exclude == "ellipsoid":
        centres = d * 0.3
    level = float(np.median(net.value(centres)))
    lo, hi = centres - half, centres + half
    plain = nb.lie_upper(net, system, lo, hi)
    mult = nb.lie_upper(net, system, lo, hi, level=level, exclude=E)
    assert np.all(mult <= plain)
    assert np.mean(mult < plain - 1e-6) >= helps
    for k in range(30):
        X = _samples(rng, lo[k], hi[k], 3000)
        keep = net.value(X) <= level
        if E is not None:
            keep &= ~E.contains(X)
        if keep.any():
            vd, _ = _vdot_and_grad(net, system, X[keep])
            assert vd.max() <= mult[k]


def test_centred_lie_form_is_the_exact_formula_on_a_quadratic_v():
    # a zero last layer makes V = eps |x|^2 exactly, and f = A x is linear: the natural bound sum_i [2 eps x_i] [f_i]
    # and the centred one Vdot(c) + sum_i |[2 eps f + A^T 2 eps x]_i| w_i have exact rational values; lie_upper
    # must be at least their minimum (soundness of both forms) and no more than round-off above it (tightness)
    A = np.array([[-1.0, 3.0], [-2.0, -0.5]])
    system = generic(lambda x: ca.vertcat(A[0, 0] * x[0] + A[0, 1] * x[1], A[1, 0] * x[0] + A[1, 1] * x[1]), 2,
                     name="bx_lin")
    base = _tanh_net(0, eps=0.5)
    net = NetworkArrays(base.Ws[:-1] + (np.zeros_like(base.Ws[-1]),), base.bs[:-1] + (np.zeros_like(base.bs[-1]),),
                        0.5)
    rng = np.random.default_rng(13)
    c = rng.uniform(-1, 1, (12, 2))
    w = rng.uniform(0.01, 0.2, (12, 2))
    lo, hi = c - w, c + w
    got = nb.lie_upper(net, system, lo, hi)
    e2 = 2 * _fr(net.eps)
    Af = [[_fr(a) for a in row] for row in A]
    active = 0
    for k in range(12):
        x = [FI(_fr(lo[k, i]), _fr(hi[k, i])) for i in range(2)]
        f = [x[0] * FI(Af[i][0]) + x[1] * FI(Af[i][1]) for i in range(2)]
        nat = sum(((x[i] * FI(e2)) * f[i]).hi for i in range(2))
        cc = [(_fr(lo[k, i]) + _fr(hi[k, i])) / 2 for i in range(2)]
        vdc = sum(e2 * cc[i] * sum(Af[i][j] * cc[j] for j in range(2)) for i in range(2))
        cen = vdc
        for i in range(2):
            gi = f[i] * FI(e2) + x[0] * FI(Af[0][i] * e2) + x[1] * FI(Af[1][i] * e2)
            cen += max(abs(gi.lo), abs(gi.hi)) * (_fr(hi[k, i]) - _fr(lo[k, i])) / 2
        ref = min(nat, cen)
        active += int(cen < nat)
        assert ref <= _fr(got[k]) <= ref + Fr(1e-12) * (abs(ref) + 1), (k, float(ref), got[k])
    assert active >= 4  # the centred form decides on several of these boxes
