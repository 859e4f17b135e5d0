"""Backward linear bound propagation (CROWN-style) of the neural V and of its Lie derivative over boxes.

Why: the first-order Taylor models of `affine.py` push every product's and every activation's remainder forward
in absolute value (`|W| e` per layer), so remainders never cancel, and they carry the network's full Jacobian
(`p x n` affine forms of n coefficients each: O(n^2 h^2) per cell).  Here the Lie derivative is written in
forward (JVP) order and every nonlinear node is replaced by a linear lower and upper relaxation in its inputs;
one backward pass substitutes them from the objective down to the state, choosing per node and sign the side
it needs (CROWN: Zhang et al., NeurIPS 2018; the Jacobian/JVP graph as in auto_LiRPA's Jacobian bounds).  No
PyPI release of auto_LiRPA handles Jacobians (0.3, 2022, pins an old torch), nor a CasADi vector field, nor is
it rigorous under float round-off, so this is written here (numpy, float64, round-off bounded below).

Graph, for `V(x) = |r|^2 + eps |x|^2`, `r = phi(x) - phi(0)`, over a box (centre z, half-widths w, `x = z + d`):

    z_1 = W_1 x + b_1,  a_k = tanh(z_k),  z_{k+1} = W_{k+1} a_k + b_{k+1},  r = z_L - phi(0)
    F = f(x)                                         (its Taylor model f(z) + Df(z) d +- e, `affine.field`)
    t_1 = W_1 F,  s_k = sech^2(z_k) * t_k,  t_{k+1} = W_{k+1} s_k,  u = W_L s_{L-1}      (u = Dphi(x) f(x))
    Vdot = 2 r . u + 2 eps x . F

Relaxations (each valid on the node inputs' ranges, which come from the forward Taylor models of `affine.py`):
* smooth scalar g (tanh, sech^2) on [l, u], with a signed enclosure [m_lo, m_hi] of g'' there: the tangent at the
  centre (g - tangent in [min(0, m_lo rho^2 / 2), max(0, m_hi rho^2 / 2)]) or the chord (g - chord in
  [-max(0, m_hi) rho^2 / 2, max(0, -m_lo) rho^2 / 2]), per side the one with the smaller offset: exact on
  pieces where g is convex or concave;
* product p q (elementwise, k entries, coefficients Lambda): `c_q p + c_p q - c_p c_q` plus a second-order bound
  of `sum_j Lambda_j dp_j dq_j` from the Taylor models of p and q (`_Pass.product`);
* square p^2 (convex): the chord above, the tangent at the centre below (exact both);
* the exclusion's quadratic form and the level term enter as in `affine.lie_upper` (per-cell multipliers
  `Vdot + l (c - V) + m (q_E - c_E)`, `l, m >= 0`), so all objectives of a cell share one backward pass.

The bound is `const + sum |Lambda_d| w`.  Round-off: every relaxation offset is widened by `64 eps_mach (1 + |a|
mag + |b|)`, every backward product `Lambda W` (k terms) adds `(k + 8) eps_mach (|Lambda| |W|) . mag` (mag the
node's largest magnitude on the box), and the concretisation `(n + 8) eps_mach` of its terms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certroa.certificates.neural import affine as af
from certroa.certificates.neural.bounds import forward as interval_forward
from certroa.certificates.neural.bounds import multiplier_candidates, tanh_dd
from certroa.certificates.neural.network import NetworkArrays
from certroa.systems.interval import Interval

_EPS = np.finfo(np.float64).eps
_TINY = 1e-300


def _sech2_dd(t: Interval) -> Interval:
    """Signed enclosure of `tanh'''(z) = -2 (1 - t^2)(1 - 3 t^2) = -2 + 8 t^2 - 6 t^4` over `t = tanh(z)` in t."""
    def k(v):
        v2 = v * v
        return -2.0 + 8.0 * v2 - 6.0 * v2 * v2
    lo, hi = np.minimum(k(t.lo), k(t.hi)), np.maximum(k(t.lo), k(t.hi))
    crit = np.sqrt(2.0 / 3.0)  # k' = 16 t - 24 t^3 = 0: t = 0 (k = -2), t = +-sqrt(2/3) (k = 2/3)
    has0 = (t.lo <= 0) & (t.hi >= 0)
    hasc = ((t.lo <= crit) & (t.hi >= crit)) | ((t.lo <= -crit) & (t.hi >= -crit))
    lo, hi = np.where(has0, -2.0, lo), np.where(hasc, 2.0 / 3.0, hi)
    pad = 1e-12 * (1.0 + np.abs(lo) + np.abs(hi))
    return Interval(np.maximum(lo - pad, -2.0 - 1e-12), np.minimum(hi + pad, 2.0 / 3.0 + 1e-12))


@dataclass
class Relax:
    """Elementwise linear relaxation `aL x + bL <= y <= aU x + bU` on the input's range (arrays `(m, k)`)."""

    aL: np.ndarray
    bL: np.ndarray
    aU: np.ndarray
    bU: np.ndarray


def relax_smooth(lo, hi, g, dg, ddg_range) -> Relax:
    """Tangent / chord relaxation of a smooth scalar g on `[lo, hi]` (module docstring); `g`, `dg` numpy
    functions, `ddg_range(lo, hi)` a signed `Interval` of g'' there."""
    c, rho = 0.5 * (lo + hi), 0.5 * (hi - lo)
    dd = ddg_range(lo, hi)
    q = 0.5 * rho * rho * (1 + 1e-12)
    gc, sc = g(c), dg(c)
    gl, gu = g(lo), g(hi)
    wide = rho > 1e-9 * (1.0 + np.abs(c))
    ch = np.where(wide, (gu - gl) / np.where(wide, hi - lo, 1.0), sc)
    # offsets of g - line, tangent (t) and chord (h), upper (U) and lower (L)
    tU, tL = np.maximum(0.0, dd.hi) * q, np.minimum(0.0, dd.lo) * q
    hU, hL = np.maximum(0.0, -dd.lo) * q, -np.maximum(0.0, dd.hi) * q
    hU, hL = np.where(wide, hU, np.inf), np.where(wide, -np.inf, hL)
    up_chord, lo_chord = hU < tU, -hL < -tL
    mag = np.maximum(np.abs(lo), np.abs(hi))
    aU = np.where(up_chord, ch, sc)
    aL = np.where(lo_chord, ch, sc)
    bU = np.where(up_chord, gl - ch * lo + hU, gc - sc * c + tU)
    bL = np.where(lo_chord, gl - ch * lo + hL, gc - sc * c + tL)
    slack = 64 * _EPS * (1.0 + np.abs(aU) * mag + np.abs(bU)) + _TINY
    slackL = 64 * _EPS * (1.0 + np.abs(aL) * mag + np.abs(bL)) + _TINY
    return Relax(aL, bL - slackL, aU, bU + slack)


def relax_tanh(lo, hi) -> Relax:
    return relax_smooth(lo, hi, np.tanh, lambda v: 1.0 - np.tanh(v) ** 2,
                        lambda a, b: tanh_dd(Interval(a, b).tanh()))


def relax_sech2(lo, hi) -> Relax:
    def g(v):
        return 1.0 - np.tanh(v) ** 2

    def dg(v):
        t = np.tanh(v)
        return -2.0 * t * (1.0 - t * t)
    return relax_smooth(lo, hi, g, dg, lambda a, b: _sech2_dd(Interval(a, b).tanh()))


def relax_square(lo, hi) -> Relax:
    """`p^2` on `[lo, hi]`: chord above, tangent at the centre below."""
    c = 0.5 * (lo + hi)
    mag = np.maximum(np.abs(lo), np.abs(hi))
    aU, bU = lo + hi, -lo * hi
    aL, bL = 2.0 * c, -c * c
    return Relax(aL, bL - 16 * _EPS * (mag * mag + np.abs(aL) * mag) - _TINY, aU,
                 bU + 16 * _EPS * (mag * mag + np.abs(aU) * mag) + _TINY)


def quad_max(S: np.ndarray, w: np.ndarray) -> np.ndarray:
    """`(m, K)` upper bound of `d^T S d` over `|d_i| <= w_i` (S `(m, K, n, n)` symmetric): the diagonal where
    positive, `|S_ij| w_i w_j` off it; rounded up."""
    diag = np.einsum("mkii,mi->mk", np.maximum(S, 0.0), w * w)
    off = np.einsum("mkij,mi,mj->mk", np.abs(S), w, w) - np.einsum("mkii,mi->mk", np.abs(S), w * w)
    n = w.shape[1]
    return (diag + np.maximum(off, 0.0)) * (1 + (n * n + 8) * _EPS) + (n * n + 8) * _EPS * np.einsum(
        "mkii,mi->mk", np.abs(S), w * w) + _TINY


def _range(u: af.Aff, w) -> tuple[np.ndarray, np.ndarray]:
    return u.lower(w), u.upper(w)


class _Pass:
    """One backward pass over m cells and K objectives: the constant part and the round-off slack `(m, K)`."""

    def __init__(self, m: int, K: int):
        self.const = np.zeros((m, K))
        self.slack = np.zeros((m, K))

    def linear(self, L: np.ndarray, W: np.ndarray, mag: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
        """`Lambda_y (m, K, o)` through `y = W x (+ b)`: `Lambda_x (m, K, i)`; mag `(m, i)` bounds |x|."""
        out = np.einsum("mko,oi->mki", L, W)
        err = np.einsum("mko,oi->mki", np.abs(L), np.abs(W)) * ((W.shape[0] + 8) * _EPS)
        self.slack += np.einsum("mki,mi->mk", err, mag)
        if b is not None:
            self.const += np.einsum("mko,o->mk", L, b)
            self.slack += (W.shape[0] + 8) * _EPS * np.einsum("mko,o->mk", np.abs(L), np.abs(b))
        return out

    def unary(self, L: np.ndarray, rx: Relax, mag: np.ndarray) -> np.ndarray:
        """`Lambda_y` through `y = g(x)` elementwise: the upper relaxation where Lambda > 0, the lower elsewhere."""
        P, N = np.maximum(L, 0.0), np.minimum(L, 0.0)
        out = P * rx.aU[:, None] + N * rx.aL[:, None]
        b = P * rx.bU[:, None] + N * rx.bL[:, None]
        self.const += np.sum(b, -1)
        self.slack += 4 * _EPS * np.sum(np.abs(b) + np.abs(out) * mag[:, None], -1)
        return out

    def product(self, L: np.ndarray, p: af.Aff, q: af.Aff, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`Lambda_y` `(m, K, k)` through `y = p * q` elementwise, p and q known by Taylor models over the cell:
        `p q = c_q p + c_p q - c_p c_q + dp dq` exactly (`dp = p - c_p = g_p . d + eps_p`), and over all k
        entries `sum_j Lambda_j dp_j dq_j <= max_d d^T S d + sum_j |Lambda_j| (s_p e_q + e_p s_q + e_p e_q)_j`,
        `S = sym(sum_j Lambda_j g_p,j g_q,j^T)`: second order, so products whose deviations cancel across j cost
        less than `sum_j |Lambda_j| rho_p rho_q` (the centre plane, measured 14x looser on Case III cells)."""
        cp, cq = p.c, q.c
        Lp, Lq = L * cq[:, None], L * cp[:, None]
        self.const -= np.einsum("mkj,mj->mk", L, cp * cq)
        S = np.einsum("mkj,mji,mjl->mkil", L, p.g, q.g)
        S = 0.5 * (S + np.swapaxes(S, -1, -2))
        self.const += quad_max(S, w)
        sp, sq = p.spread(w), q.spread(w)
        self.const += np.einsum("mkj,mj->mk", np.abs(L), sp * q.e + p.e * sq + p.e * q.e)
        n = w.shape[1]
        mag = np.einsum("mkj,mji,mjl->mkil", np.abs(L), np.abs(p.g), np.abs(q.g))
        self.slack += (2 * n + p.g.shape[1] + 16) * _EPS * (np.einsum("mkil,mi,ml->mk", mag, w, w)
                                                               + np.einsum("mkj,mj->mk", np.abs(L), np.abs(cp * cq)))
        magp, magq = np.abs(cp) + sp + p.e, np.abs(cq) + sq + q.e
        self.slack += 4 * _EPS * np.sum(np.abs(Lp) * magp[:, None] + np.abs(Lq) * magq[:, None], -1)
        return Lp, Lq

    def affine(self, L: np.ndarray, u: af.Aff) -> np.ndarray:
        """`Lambda_y` through a node known by its Taylor model `c + g . d +- e` (e.g. f): `Lambda_d`."""
        self.const += np.sum(L * u.c[:, None] + np.abs(L) * u.e[:, None], -1)
        Ld = np.einsum("mko,moi->mki", L, u.g)
        self.slack += (u.g.shape[1] + 8) * _EPS * np.sum(np.abs(L) * (np.abs(u.c) + u.e)[:, None], -1)
        return Ld

    def bound(self, Ld: np.ndarray, w: np.ndarray) -> np.ndarray:
        """`(m, K)` upper bound `const + sum |Lambda_d| w` (plus every slack)."""
        spread = np.einsum("mki,mi->mk", np.abs(Ld), w)
        out = self.const + spread + self.slack + (w.shape[1] + 8) * _EPS * (np.abs(self.const) + spread)
        return out * (1 + 1e-13) + np.abs(out) * 1e-13 + _TINY


@dataclass
class Forward:
    """Forward Taylor models of the graph's nodes over the cells (the relaxations' input ranges)."""

    z: list           # pre-activations z_1 .. z_L (Aff)
    r: af.Aff         # phi - phi(0)
    x: af.Aff
    F: af.Aff | None  # f(x)
    t: list           # t_k (JVP)
    sig: list         # sech^2(z_k)
    s: list           # s_k = sig_k t_k
    u: af.Aff | None  # Dphi f
    phi0: Interval    # phi(0), (1, p)


def forward(net: NetworkArrays, system, lo, hi, z, w, lie: bool = True) -> Forward:
    """The nodes' Taylor models (value chain, and the JVP chain when `lie`)."""
    m, n = z.shape
    x = af.variable(z, w)
    a, zs = x, []
    for k, (W, b) in enumerate(zip(net.Ws, net.bs, strict=True)):
        zk = af.linear(W, a, w, b)
        zs.append(zk)
        if k < len(net.Ws) - 1:
            a = af.tanh(zk, w)
    phi0 = interval_forward(net, np.zeros((1, n)), np.zeros((1, n)), second=False)[0]
    r = af.add(zs[-1], af.constant(Interval(np.broadcast_to(phi0.lo, zs[-1].c.shape),
                                            np.broadcast_to(phi0.hi, zs[-1].c.shape)), n), w, 1.0, -1.0)
    F = u = None
    ts, sigs, ss = [], [], []
    if lie:
        F = af.field(system, lo, hi, z, w)
        prev = F
        for k, W in enumerate(net.Ws[:-1]):
            tk = af.linear(W, prev, w)
            sk_sig = af.sech2(zs[k], w)
            sk = af.mul(sk_sig, tk, w)
            ts.append(tk)
            sigs.append(sk_sig)
            ss.append(sk)
            prev = sk
        u = af.linear(net.Ws[-1], prev, w)
    return Forward(zs, r, x, F, ts, sigs, ss, u, phi0)


def _mag(u: af.Aff, w) -> np.ndarray:
    lo, hi = _range(u, w)
    return np.maximum(np.abs(lo), np.abs(hi))


def _value_chain(net, fw: Forward, ps: _Pass, Lr: np.ndarray, Lz_extra: list, w) -> np.ndarray:
    """Backward from `Lambda_r` (plus coefficients already on each z_k from the JVP chain) to `Lambda_x`."""
    L = len(net.Ws)
    Lz = Lr + Lz_extra[L - 1]
    for k in range(L - 1, 0, -1):
        ak_mag = np.ones((Lz.shape[0], net.Ws[k].shape[1]))  # |tanh| <= 1
        La = ps.linear(Lz, net.Ws[k], ak_mag, net.bs[k])
        lo, hi = _range(fw.z[k - 1], w)
        Lz = ps.unary(La, relax_tanh(lo, hi), _mag(fw.z[k - 1], w)) + Lz_extra[k - 1]
    return ps.linear(Lz, net.Ws[0], _mag(fw.x, w), net.bs[0])


def objective_upper(net: NetworkArrays, system, fw: Forward, z, w, alpha: np.ndarray, beta: np.ndarray,
                    extra: af.Aff | None, mu: np.ndarray | None, kappa: np.ndarray) -> np.ndarray:
    """`(m, K)` upper bounds of `alpha Vdot + beta V + mu * extra + kappa` (alpha >= 0, any beta, mu >= 0; each
    `(m, K)`); `extra` a Taylor model of a scalar (e.g. `q_E - c_E`), or None."""
    m, K = alpha.shape
    n, L = z.shape[1], len(net.Ws)
    ps = _Pass(m, K)
    ps.const += kappa
    Ld = np.zeros((m, K, n))
    Lx = np.zeros((m, K, n))
    Lr = np.zeros((m, K, net.Ws[-1].shape[0]))
    Lz_extra = [np.zeros((m, K, W.shape[0])) for W in net.Ws]
    rng_r = _range(fw.r, w)
    rng_x = (z - w, z + w)
    if fw.u is not None and np.any(alpha != 0):
        p = net.Ws[-1].shape[0]
        Lr_u, Lu = ps.product(np.broadcast_to(2.0 * alpha[:, :, None], (m, K, p)), fw.r, fw.u, w)
        Lr += Lr_u
        Lx_F, LF = ps.product(np.broadcast_to(2.0 * net.eps * alpha[:, :, None], (m, K, n)), fw.x, fw.F, w)
        Lx += Lx_F
        Ls = ps.linear(Lu, net.Ws[-1], _mag(fw.s[-1], w))
        for k in range(L - 2, -1, -1):
            Lsig, Lt = ps.product(Ls, fw.sig[k], fw.t[k], w)
            zl, zh = _range(fw.z[k], w)
            Lz_extra[k] = Lz_extra[k] + ps.unary(Lsig, relax_sech2(zl, zh), _mag(fw.z[k], w))
            Ls = ps.linear(Lt, net.Ws[k], _mag(fw.s[k - 1] if k > 0 else fw.F, w))
        LF = LF + Ls
        Ld += ps.affine(LF, fw.F)
    if np.any(beta != 0):
        Lr += ps.unary(np.broadcast_to(beta[:, :, None], Lr.shape).copy(), relax_square(*rng_r), _mag(fw.r, w))
        Lx += ps.unary(np.broadcast_to(net.eps * beta[:, :, None], Lx.shape).copy(), relax_square(*rng_x),
                       np.maximum(np.abs(rng_x[0]), np.abs(rng_x[1])))
    # r = z_L - phi(0), phi(0) in an interval: Lambda_r . r <= Lambda_r . z_L - Lambda+ . phi0_lo - Lambda- . phi0_hi
    p0l, p0h = fw.phi0.lo[0], fw.phi0.hi[0]
    ps.const += -np.einsum("mkp,p->mk", np.maximum(Lr, 0.0), p0l) - np.einsum("mkp,p->mk", np.minimum(Lr, 0.0), p0h)
    ps.slack += 8 * _EPS * np.einsum("mkp,p->mk", np.abs(Lr), np.maximum(np.abs(p0l), np.abs(p0h)))
    Lx += _value_chain(net, fw, ps, Lr, Lz_extra, w)
    if extra is not None and mu is not None:
        ps.const += mu * (extra.c[:, None] + extra.e[:, None])
        Ld += mu[:, :, None] * extra.g[:, None, :]
        ps.slack += 8 * _EPS * mu * (np.abs(extra.c)[:, None] + extra.e[:, None])
    # x = z + d
    ps.const += np.einsum("mki,mi->mk", Lx, z)
    ps.slack += (n + 8) * _EPS * np.einsum("mki,mi->mk", np.abs(Lx), np.abs(z))
    return ps.bound(Ld + Lx, w)


def _cells(lo, hi):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    z = 0.5 * (lo + hi)
    return lo, hi, z, np.maximum(hi - z, z - lo) * (1 + 1e-13)


def value_bounds(net: NetworkArrays, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """`(m,)` guaranteed `(inf, sup)` of V over each box (backward pass on -V and V)."""
    lo, hi, z, w = _cells(lo, hi)
    m = z.shape[0]
    fw = forward(net, None, lo, hi, z, w, lie=False)
    up = objective_upper(net, None, fw, z, w, np.zeros((m, 2)), np.array([[-1.0, 1.0]]).repeat(m, 0), None, None,
                         np.zeros((m, 2)))
    return np.maximum(-up[:, 0], 0.0), up[:, 1]


def lie_upper(net: NetworkArrays, system, lo, hi, level: float | None = None, exclude=None,
              combine: bool = True) -> np.ndarray:
    """`(m,)` guaranteed upper bounds of `Vdot` over each box, or over its part in `{V <= level}` outside E (the
    multiplier objectives of `affine.lie_upper`, the candidates from the JVP Taylor model's slopes); the smaller
    of the backward bound and the JVP Taylor model itself (`combine`; else the backward bound alone)."""
    lo, hi, z, w = _cells(lo, hi)
    m = z.shape[0]
    fw = forward(net, system, lo, hi, z, w, lie=True)
    x = fw.x
    Vd = af.add(af.total(af.mul(fw.r, fw.u, w), 1, w), af.total(af.mul(x, fw.F, w), 1, w), w, 2.0, 2.0 * net.eps)
    best = Vd.upper(w) if combine else np.full(m, np.inf)
    terms, slopes = [], []
    V = None
    if level is not None:
        V = af.add(af.total(af.square(fw.r, w), 1, w), af.total(af.square(x, w), 1, w), w, 1.0, net.eps)
        terms.append("level")
        slopes.append(-V.g)
    ex = af.exclusion_form(exclude, z, w) if exclude is not None else None
    if ex is not None:
        terms.append("exclude")
        slopes.append(ex.g)
    cands = [[np.zeros(m) for _ in terms]] + (multiplier_candidates(Vd.g, slopes, w) if terms else [])
    K = len(cands)
    alpha = np.ones((m, K))
    beta, mu, kappa = np.zeros((m, K)), np.zeros((m, K)), np.zeros((m, K))
    for j, lams in enumerate(cands):
        for name, lam in zip(terms, lams, strict=True):
            if name == "level":
                beta[:, j] -= lam
                kappa[:, j] += lam * float(level)
            else:
                mu[:, j] += lam
    up = objective_upper(net, system, fw, z, w, alpha, beta, ex, mu if ex is not None else None, kappa)
    return np.minimum(best, up.min(1))
