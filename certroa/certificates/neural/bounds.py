"""Rigorous per-box bounds of the neural V, its gradient, its Hessian and its Lie derivative.

Forward-mode interval propagation through the tanh MLP (float64 numpy, outward rounded; no sampling).
For every box `[lo_k, hi_k]` it encloses, layer by layer, the pre-activations `z`, their Jacobians `Dz`
`(m, h, n)` and second derivatives `D2z` `(m, h, n, n)`:

    a = tanh(z),  Da = s1 Dz,  D2a = s2 (Dz (x) Dz) + s1 D2z,
    s1 = tanh'(z) = 1 - a^2,   s2 = tanh''(z) = -2 a (1 - a^2),

then, with `r = phi(x) - phi(0)` and `J = Dphi`,

    V = ||r||^2 + eps ||x||^2,   grad V = 2 J^T r + 2 eps x,   Hess V = 2 (J^T J + sum_p r_p D2phi_p + eps I).

Linear layers use the centre-radius form `W [c - d, c + d] = [Wc - |W| d, Wc + |W| d]` plus a bound of the
float round-off of the dot products (`(k + 4) eps_mach (|W| (|c| + d) + |b|)`); elementwise products use the
outward-rounded `certroa.systems.interval.Interval`.  Two refinements are intersected with the natural
enclosure (both rigorous by the mean-value theorem, `w` = the box half-widths, `x_c` its centre):

    V(x)    in V(x_c) +- sum_i sup|d_i V| w_i,
    Vdot(x) <= Vdot(x_c) + sum_i sup|d_i Vdot| w_i,   grad Vdot = Hess V f + Df^T grad V,

with `V(x_c)`, `Vdot(x_c)` themselves enclosed by the same interval pass on the degenerate box `[x_c, x_c]`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certroa.certificates.neural.network import NetworkArrays
from certroa.systems.interval import Interval
from certroa.systems.interval import round_down as _down
from certroa.systems.interval import round_up as _up

_EPS = np.finfo(np.float64).eps
_TINY = 1e-300
_T_CRIT = 1.0 / np.sqrt(3.0)          # tanh'' is extremal where tanh = +-1/sqrt(3)
_S2_PEAK = 4.0 / (3.0 * np.sqrt(3.0)) * (1 + 1e-12)  # max |tanh''|, rounded up
_SVD_SLACK = 1e-12


def _linear(W: np.ndarray, X: Interval, b: np.ndarray | None = None) -> Interval:
    """Enclosure of `W x (+ b)` for x in the interval `X` `(m, in, ...)` along axis 1."""
    mid = 0.5 * (X.lo + X.hi)
    rad = _up(np.maximum(X.hi - mid, mid - X.lo))
    absW = np.abs(W)
    c = np.einsum("oi,mi...->mo...", W, mid)
    r = np.einsum("oi,mi...->mo...", absW, rad)
    mag = np.einsum("oi,mi...->mo...", absW, np.abs(mid) + rad)
    if b is not None:
        shape = (1, -1) + (1,) * (c.ndim - 2)
        c = c + b.reshape(shape)
        mag = mag + np.abs(b).reshape(shape)
    err = (W.shape[1] + 4) * _EPS * mag + (W.shape[1] + 4) * _TINY
    return Interval(_down(c - r - err, 2), _up(c + r + err, 2))


def _isum(X: Interval, axis: int) -> Interval:
    """Outward-rounded sum of an interval array along `axis`."""
    k = X.lo.shape[axis]
    err_lo = k * _EPS * np.sum(np.abs(X.lo), axis=axis) + k * _TINY
    err_hi = k * _EPS * np.sum(np.abs(X.hi), axis=axis) + k * _TINY
    return Interval(_down(np.sum(X.lo, axis=axis) - err_lo), _up(np.sum(X.hi, axis=axis) + err_hi))


def tanh_dd(t: Interval) -> Interval:
    """Enclosure of `q(t) = -2 t (1 - t^2)` (= tanh''(z) with t = tanh(z)) over `t`.

    q is evaluated in plain float64 at the ends as `2 (v v v) - 2 v`: three roundings, so it is off by at most
    `6.01 eps |v|^3 + 2 eps |v| <= 8.01 eps (|v|^3 + |v|)` (eps = eps_mach); the ends are widened by twice that
    bound, `16 eps (1 + |v|^3 + |v|)` of the larger end.  As sound as interval products at the ends and ~10x
    cheaper (this ran on every cell of the crown and affine bounds: 17 % of a Case II verifier call's time,
    benchmarks/results/neural_issue17.md session 10)."""
    def q(v):
        return 2.0 * (v * v * v) - 2.0 * v
    ql, qh = q(t.lo), q(t.hi)
    lo, hi = np.minimum(ql, qh), np.maximum(ql, qh)
    big = np.maximum(np.abs(t.lo), np.abs(t.hi))
    pad = 16.0 * _EPS * (1.0 + big * big * big + big) + _TINY
    lo, hi = lo - pad, hi + pad
    tol = 1e-9
    has_min = (t.lo <= _T_CRIT + tol) & (t.hi >= _T_CRIT - tol)    # q(+1/sqrt3) = -peak
    has_max = (t.lo <= -_T_CRIT + tol) & (t.hi >= -_T_CRIT - tol)  # q(-1/sqrt3) = +peak
    lo = np.where(has_min, -_S2_PEAK, lo)
    hi = np.where(has_max, _S2_PEAK, hi)
    return Interval(np.maximum(lo, -_S2_PEAK), np.minimum(hi, _S2_PEAK))


def forward(net: NetworkArrays, lo: np.ndarray, hi: np.ndarray, second: bool = True):
    """Interval enclosures of `phi` `(m, p)`, `Dphi` `(m, p, n)` and (if `second`) `D2phi` `(m, p, n, n)`.

    Each pre-activation enclosure is intersected with its mean-value form `z(x_c) +- |Dz| w`, where `z(x_c)`
    comes from the same interval pass on the degenerate box at the centre (this keeps the wrapping effect of
    naive interval propagation from compounding over the layers).
    """
    m, n = lo.shape
    xc = 0.5 * (lo + hi)
    w = _up(np.maximum(hi - xc, xc - lo))
    point = bool(np.all(lo == hi))
    a, ac = Interval(lo, hi), Interval(xc, xc)
    J = Interval(np.broadcast_to(np.eye(n), (m, n, n)).copy())
    H = None
    L = len(net.Ws)
    for k, (W, b) in enumerate(zip(net.Ws, net.bs, strict=True)):
        z = _linear(W, a, b)
        Jz = _linear(W, J)
        if not point:
            zc = _linear(W, ac, b)
            spread = _up(np.einsum("mhn,mn->mh", Jz.mag, w) * (1 + 4 * _EPS) + _TINY)
            z = Interval(np.maximum(z.lo, _down(zc.lo - spread)), np.minimum(z.hi, _up(zc.hi + spread)))
        Hz = _linear(W, H) if (second and H is not None) else None
        if k == L - 1:
            return z, Jz, Hz
        a = z.tanh()
        if not point:
            ac = zc.tanh()
        s1 = Interval(1.0) - a.sq()
        s1 = Interval(np.maximum(s1.lo, 0.0), np.minimum(s1.hi, 1.0))
        J = Interval(s1.lo[:, :, None], s1.hi[:, :, None]) * Jz
        if second:
            s2 = tanh_dd(a)
            outer = Interval(Jz.lo[:, :, :, None], Jz.hi[:, :, :, None]) * Interval(Jz.lo[:, :, None, :],
                                                                                   Jz.hi[:, :, None, :])
            H = Interval(s2.lo[:, :, None, None], s2.hi[:, :, None, None]) * outer
            if Hz is not None:
                H = H + Interval(s1.lo[:, :, None, None], s1.hi[:, :, None, None]) * Hz
    raise AssertionError("unreachable")


@dataclass
class NetEnclosure:
    """Interval enclosures over boxes: V `(m,)`, grad V `(m, n)`, Hess V `(m, n, n)` (None if not asked)."""

    v: Interval
    grad: Interval
    hess: Interval | None


def enclose(net: NetworkArrays, lo: np.ndarray, hi: np.ndarray, second: bool = True) -> NetEnclosure:
    """Natural interval enclosures of V, grad V (and Hess V) over each box `[lo_k, hi_k]` (`(m, n)` each)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    n = lo.shape[1]
    phi, J, Hphi = forward(net, lo, hi, second)
    phi0 = forward(net, np.zeros((1, n)), np.zeros((1, n)), second=False)[0]
    r = phi - Interval(phi0.lo, phi0.hi)
    x = Interval(lo, hi)
    v = _isum(r.sq(), 1) + _isum(x.sq(), 1) * net.eps
    rr = Interval(r.lo[:, :, None], r.hi[:, :, None])
    grad = (_isum(J * rr, 1) + x * net.eps) * 2.0
    hess = None
    if second:
        JtJ = _isum(Interval(J.lo[:, :, :, None], J.hi[:, :, :, None]) * Interval(J.lo[:, :, None, :],
                                                                                   J.hi[:, :, None, :]), 1)
        rH = _isum(Interval(r.lo[:, :, None, None], r.hi[:, :, None, None]) * Hphi, 1)
        hess = (JtJ + rH + Interval(net.eps * np.eye(n))) * 2.0
    return NetEnclosure(v, grad, hess)


def spectral_sup(M: Interval) -> np.ndarray:
    """`(m,)` upper bounds of `||A||_2` over all A in the interval matrices `M` `(m, n, n)`.

    The smaller of `|| |A|_max ||_2` and `||mid||_2 + ||rad||_2`, each with a LAPACK backward-error slack.
    """
    mag = M.mag
    mid = 0.5 * (M.lo + M.hi)
    rad = _up(np.maximum(M.hi - mid, mid - M.lo))

    def norm2(A):
        s = np.linalg.norm(A, ord=2, axis=(1, 2))
        fro = np.sqrt(np.sum(A * A, axis=(1, 2)))
        return np.minimum(s * (1 + _SVD_SLACK) + A.shape[1] * _EPS * fro, fro * (1 + 1e-15))

    return np.minimum(norm2(mag), (norm2(mid) + norm2(rad)) * (1 + 1e-15))


def vec_norm_sup(X: Interval) -> np.ndarray:
    """`(m,)` upper bounds of `||x||_2` over the interval vectors `X` `(m, n)`."""
    return np.sqrt(np.sum(X.mag**2, axis=1)) * (1 + 1e-15) + _TINY


def value_interval(net: NetworkArrays, lo: np.ndarray, hi: np.ndarray, enc: NetEnclosure | None = None) -> Interval:
    """Enclosure of V over each box: the natural one intersected with the mean-value form."""
    enc = enclose(net, lo, hi, second=False) if enc is None else enc
    c = 0.5 * (lo + hi)
    w = _up(np.maximum(hi - c, c - lo))
    vc = enclose(net, c, c, second=False).v
    spread = _up(np.sum(enc.grad.mag * w, axis=1) * (1 + 4 * _EPS))
    return Interval(np.maximum(enc.v.lo, _down(vc.lo - spread)), np.minimum(enc.v.hi, _up(vc.hi + spread)))


def lie_upper(net: NetworkArrays, system, lo: np.ndarray, hi: np.ndarray,
              enc: NetEnclosure | None = None, level: float | None = None, exclude=None) -> np.ndarray:
    """`(m,)` guaranteed upper bounds of `Vdot = grad V . f` over each box (centred form, see module doc), or,
    when `level` / `exclude` are given, of `Vdot` on the part of the box the verifier must prove
    (`{V <= level}` outside the exclusion set E; `multiplier_upper`)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    enc = enclose(net, lo, hi, second=True) if enc is None or enc.hess is None else enc
    f = Interval(*system.f_interval(lo, hi))
    Df = Interval(*system.jacobian_interval(lo, hi))  # [k, i, j] = d f_i / d x_j
    natural = _isum(enc.grad * f, 1).hi
    hf = _isum(enc.hess * Interval(f.lo[:, None, :], f.hi[:, None, :]), 2)           # (Hess V f)_i
    dg = Interval(enc.grad.lo[:, :, None], enc.grad.hi[:, :, None])
    dfg = _isum(Df * dg, 1)                                                           # (Df^T grad V)_j
    grad_g = hf + dfg
    c = 0.5 * (lo + hi)
    w = _up(np.maximum(hi - c, c - lo))
    cen = enclose(net, c, c, second=False)
    gc = _isum(cen.grad * Interval(*system.f_interval(c, c)), 1).hi
    centred = _up(gc + _up(np.sum(grad_g.mag * w, axis=1) * (1 + 4 * _EPS)))
    out = np.minimum(natural, centred)
    terms = []
    if level is not None:  # (level - V) >= 0 on {V <= level}; gradient -grad V
        terms.append((_up(float(level) - cen.v.lo), -enc.grad))
    if exclude is not None:
        terms.append(_exclusion_term(exclude, c, w, lo, hi))
    if terms:
        out = np.minimum(out, multiplier_upper(gc, grad_g, terms, w))
    return out


def _exclusion_term(E, z: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """`(q(z) - c_E)` upper bound `(m,)` and the interval gradient of q over the boxes, where E = `{q <= c_E}`:
    `q = x^T P x` (QuadraticSublevel) or `|x - centre|^2` (Ball).  `q - c_E >= 0` outside E."""
    from certroa.regions import Ball

    if isinstance(E, Ball):
        d = Interval(z - E.center)
        dq = _isum(d.sq(), 1) - float(E.radius) ** 2
        box = Interval(lo - E.center, hi - E.center)
        return _up(dq.hi), Interval(_down(2.0 * box.lo), _up(2.0 * box.hi))
    P = np.asarray(E.P, float)
    zi = Interval(z)
    q = _isum(zi * _linear(P, zi), 1) - float(E.c)
    return q.hi, _linear(2.0 * P, Interval(lo, hi))


def multiplier_upper(gc: np.ndarray, grad_g: Interval, terms: list, w: np.ndarray) -> np.ndarray:
    """Lagrangian (S-procedure) bound per box: `(m,)` upper bounds of `Vdot` on `{x in box : s_k(x) >= 0 all k}`.

    Each term k is `(s_k(z)_hi, grad s_k over the box)` with `s_k >= 0` on the set to prove: `level - V` on
    `{V <= level}`, `q - c_E` outside E.  For any multipliers `lambda_k >= 0`, `h = Vdot + sum_k lambda_k s_k` is
    `>= Vdot` on that set, and by the mean-value theorem
    `sup_box h <= Vdot(z)_hi + sum_k lambda_k s_k(z)_hi + sum_i sup|d_i h| w_i`,
    `grad h in grad Vdot_box + sum_k lambda_k grad s_k_box`; so a negative bound proves `Vdot < 0` on the part
    of the box inside `{V <= level}` and outside E, while the parts outside it (where `s_k < 0`) only lower h.

    The multipliers are chosen per box by least squares on the midpoint gradients (what they cancel is the
    gradient term: near the level set Vdot grows along grad V, near E it falls along grad q), among a few
    candidates (each term alone and all together, clipped at 0); every candidate gives a valid bound and the
    least is kept.
    """
    best = np.full(gc.shape, np.inf)
    a = 0.5 * (grad_g.lo + grad_g.hi)
    for lams in multiplier_candidates(a, [0.5 * (t[1].lo + t[1].hi) for t in terms], w):
        val, grad = Interval(gc), grad_g
        for lam, (s_hi, s_grad) in zip(lams, terms, strict=True):
            val = val + Interval(lam) * Interval(s_hi)
            grad = grad + Interval(lam[:, None]) * s_grad
        bound = _up(val.hi + _up(np.sum(grad.mag * w, axis=1) * (1 + 4 * _EPS)))
        best = np.minimum(best, bound)
    return best


def multiplier_candidates(a: np.ndarray, bs: list, w: np.ndarray) -> list:
    """Candidate multipliers, a list of `[l_1, ..., l_K]` (each `(m,)`, `>= 0`): each term alone and (for two
    terms) both together, by least squares of the weighted gradient `|w (a + sum_k l_k b_k)|_2`; `a` `(m, n)` is
    the midpoint gradient of Vdot, `bs` those of the terms.  Any choice is sound; these make the gradient term
    small."""
    if not bs:
        return []
    w2 = w * w
    out = []
    for k, b in enumerate(bs):
        lam = np.maximum(0.0, -np.sum(w2 * a * b, 1) / (np.sum(w2 * b * b, 1) + _TINY))
        out.append([lam if j == k else np.zeros_like(lam) for j in range(len(bs))])
    if len(bs) == 2:
        b0, b1 = bs
        A00, A01, A11 = np.sum(w2 * b0 * b0, 1), np.sum(w2 * b0 * b1, 1), np.sum(w2 * b1 * b1, 1)
        r0, r1 = -np.sum(w2 * a * b0, 1), -np.sum(w2 * a * b1, 1)
        det = A00 * A11 - A01 * A01 + _TINY
        out.append([np.maximum(0.0, (A11 * r0 - A01 * r1) / det), np.maximum(0.0, (A00 * r1 - A01 * r0) / det)])
    return out
