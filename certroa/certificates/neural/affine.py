"""First-order Taylor models (affine forms with a remainder) of the neural V and of its Lie derivative over boxes.

Why: interval propagation through the tanh layers loses the correlation between a quantity and the state, so
the enclosures of grad V and Hess V over a box of half-width w are wide in proportion to w with a large constant
(measured, Case II, w = 0.05: the interval bound of `sum_i |d_i Vdot| w_i` is 60x the true value).  An affine
form keeps that correlation exactly to first order and pushes every loss into an O(w^2) remainder.

Over a box with centre z and half-widths w (`x = z + d`, `|d_i| <= w_i`) a quantity u is held as

    u(x) in c + g . d + [-e, e]          (c: value, g: (n,) coefficients, e >= 0: remainder radius),

for every x of the box (rigorous, float round-off included).  Operations, `s_u = sum_i |g_i| w_i`:

* linear map `W u + b`: exact in (c, g); e -> |W| e;
* product `u v`: c_u c_v + (c_u g_v + c_v g_u) . d, remainder |c_u| e_v + |c_v| e_u + (s_u + e_u)(s_v + e_v);
* smooth scalar phi(u) (tanh, sech^2): phi(c) + phi'(c) g . d, remainder |phi'(c)| e + sup|phi''| rho^2 / 2,
  `rho = s_u + e_u`, sup over the range `[c - rho, c + rho]` (Taylor with Lagrange remainder);
* the field: `f(z) + Df(z) d` with remainder `|D2f|_box w w / 2` (intervals of the CasADi graph) or, when f is not
  twice differentiable, `|Df_box - Df(z)| w` (mean value with the Clarke Jacobian).  Every term is enclosed per
  cell around its own centre z, so nothing here assumes f(0) = 0 (the equilibrium enters only through the
  exclusion set, built around `System.equilibrium_box`).

Through the network `a_k = tanh(z_k)`, `J_k = sech^2(z_k) (W_k J_{k-1})` (the Jacobian, each entry an affine form),
then `r = phi - phi(0)`, `V = |r|^2 + eps |x|^2`, `grad V = 2 J^T r + 2 eps x`, `Vdot = grad V . f`, and

    sup_box Vdot <= c + sum_i |g_i| w_i + e.

Round-off: each operation adds `(k + 8) eps_mach` times the magnitude of what it summed (k terms) to e, and e is
rounded up by a relative 1e-13 (it is a sum of a few non-negative float terms); tanh gets 4 ulps.
Why by hand: no maintained vectorised affine-arithmetic / Taylor-model package for numpy exists on PyPI, and the
linear-bound-propagation tools (auto_LiRPA) bound networks, not the Lie derivative of a network through CasADi
dynamics, and are not rigorous under float round-off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certroa.certificates.neural.bounds import forward, multiplier_candidates, tanh_dd
from certroa.certificates.neural.network import NetworkArrays
from certroa.systems.interval import Interval

_EPS = np.finfo(np.float64).eps
_TINY = 1e-300
_GROW = 1 + 1e-13


@dataclass
class Aff:
    """Affine forms over m boxes: value `c` `(m, *S)`, coefficients `g` `(m, *S, n)`, remainder `e` `(m, *S)`."""

    c: np.ndarray
    g: np.ndarray
    e: np.ndarray

    def spread(self, w: np.ndarray) -> np.ndarray:
        """`sum_i |g_i| w_i` `(m, *S)`, rounded up."""
        return _span(self.g, w)

    def upper(self, w: np.ndarray) -> np.ndarray:
        """Guaranteed `sup` over the box (per entry)."""
        r = self.spread(w) + self.e
        return self.c + r + (np.abs(self.c) + r) * 1e-13 + _TINY

    def lower(self, w: np.ndarray) -> np.ndarray:
        """Guaranteed `inf` over the box (per entry)."""
        r = self.spread(w) + self.e
        return self.c - r - (np.abs(self.c) + r) * 1e-13 - _TINY


def _span(g: np.ndarray, w: np.ndarray) -> np.ndarray:
    # the n products accumulated one coordinate at a time: the same sum in the same order as `np.sum` over the
    # short last axis (bit-identical for n < 8, numpy's pairwise block), 5-8x faster on (m, k, n) arrays; _GROW
    # covers the n-term rounding either way
    wb = w.reshape((w.shape[0],) + (1,) * (g.ndim - 2) + (w.shape[1],))
    ag = np.abs(g)
    out = ag[..., 0] * wb[..., 0]
    for i in range(1, g.shape[-1]):
        out += ag[..., i] * wb[..., i]
    return out * _GROW


def _mag_slack(c: np.ndarray) -> np.ndarray:
    return 8 * _EPS * np.abs(c)


def variable(z: np.ndarray, w: np.ndarray) -> Aff:
    """The state x itself over the boxes (centre z, half-widths w): exact."""
    m, n = z.shape
    return Aff(z.copy(), np.broadcast_to(np.eye(n), (m, n, n)).copy(), np.zeros((m, n)))


def constant(iv: Interval, n: int) -> Aff:
    """A quantity known only as an interval over the box (no slope)."""
    c = 0.5 * (iv.lo + iv.hi)
    e = np.maximum(iv.hi - c, c - iv.lo) * _GROW + _mag_slack(c) + _TINY
    return Aff(c, np.zeros(c.shape + (n,)), e)


def _times(W: np.ndarray, X: np.ndarray) -> np.ndarray:
    """`W X` along axis 1 of X (`(m, k, ...)` -> `(m, o, ...)`), as one batched matrix product: the same sums as
    `einsum("ok,mk...->mo...")`, 4-14x faster on the verifier's (m, 16, n) arrays; the summation order differs,
    which every error term here allows (`(k + 8) eps_mach` of the magnitudes holds for any order)."""
    m, k = X.shape[0], X.shape[1]
    return np.matmul(W, X.reshape(m, k, -1)).reshape((m, W.shape[0]) + X.shape[2:])


def linear(W: np.ndarray, u: Aff, w: np.ndarray, b: np.ndarray | None = None) -> Aff:
    """`W u (+ b)` along axis 1 of u (u.c `(m, k, ...)`, W `(o, k)`)."""
    k = W.shape[1]
    aW = np.abs(W)
    c = _times(W, u.c)
    cmag = _times(aW, np.abs(u.c))
    if b is not None:
        shape = (1, -1) + (1,) * (c.ndim - 2)
        c = c + b.reshape(shape)
        cmag = cmag + np.abs(b).reshape(shape)
    g = _times(W, u.g)
    gmag = _times(aW, np.abs(u.g))
    e = _times(aW, u.e)
    e = (e + (k + 8) * _EPS * (cmag + _span(gmag, w))) * _GROW + _TINY
    return Aff(c, g, e)


def mul(u: Aff, v: Aff, w: np.ndarray) -> Aff:
    """Elementwise product (shapes broadcast, the coefficient axis last)."""
    su, sv = u.spread(w), v.spread(w)
    c = u.c * v.c
    g1, g2 = u.c[..., None] * v.g, v.c[..., None] * u.g
    g = g1 + g2
    e = (np.abs(u.c) * v.e + np.abs(v.c) * u.e + (su + u.e) * (sv + v.e)
         + 8 * _EPS * (np.abs(c) + _span(np.abs(g1) + np.abs(g2), w)))
    return Aff(c, g, e * _GROW + _TINY)


def square(u: Aff, w: np.ndarray) -> Aff:
    """`u^2 = c^2 + 2 c g . d + 2 c eps + (g . d + eps)^2`, `|eps| <= e`: the last term lies in `[0, (s + e)^2]`, so
    it is held as its midpoint plus a radius (half the symmetric product remainder, and never below 0)."""
    q = u.spread(w) + u.e
    q = q * q * _GROW
    g = 2.0 * u.c[..., None] * u.g
    c = u.c * u.c + 0.5 * q
    e = 2.0 * np.abs(u.c) * u.e + 0.5 * q + 8 * _EPS * (np.abs(c) + _span(g, w))
    return Aff(c, g, e * _GROW + _TINY)


def add(u: Aff, v: Aff, w: np.ndarray, a: float = 1.0, b: float = 1.0) -> Aff:
    """`a u + b v` (a, b floats)."""
    c = a * u.c + b * v.c
    g = a * u.g + b * v.g
    mag = np.abs(a * u.c) + np.abs(b * v.c) + _span(np.abs(a * u.g) + np.abs(b * v.g), w)
    e = abs(a) * u.e + abs(b) * v.e + 8 * _EPS * mag
    return Aff(c, g, e * _GROW + _TINY)


def total(u: Aff, axis: int, w: np.ndarray) -> Aff:
    """Sum over a value axis (not the coefficient axis)."""
    k = u.c.shape[axis]
    c, g, e = np.sum(u.c, axis), np.sum(u.g, axis), np.sum(u.e, axis)
    mag = np.sum(np.abs(u.c), axis) + _span(np.sum(np.abs(u.g), axis), w)
    return Aff(c, g, (e + (k + 8) * _EPS * mag) * _GROW + _TINY)


def _apply(u: Aff, w: np.ndarray, value: np.ndarray, slope: np.ndarray, curv: np.ndarray) -> Aff:
    """phi(u) given phi(c) `value`, phi'(c) `slope` (each with a few ulps of error) and `curv` >= sup|phi''| on
    the range of u."""
    rho = u.spread(w) + u.e
    g = slope[..., None] * u.g
    e = (np.abs(slope) * u.e + 0.5 * curv * rho * rho
         + 64 * _EPS * (np.abs(value) + rho + 1.0) + 8 * _EPS * _span(g, w))
    return Aff(value, g, e * _GROW + _TINY)


def _range(u: Aff, w: np.ndarray) -> Interval:
    return Interval(u.lower(w), u.upper(w))


def tanh(u: Aff, w: np.ndarray) -> Aff:
    """tanh(u): phi' = 1 - t^2, |phi''| = |tanh''| bounded on the range (`bounds.tanh_dd`)."""
    t = np.tanh(u.c)
    curv = tanh_dd(_range(u, w).tanh()).mag
    return _apply(u, w, t, 1.0 - t * t, curv)


def sech2(u: Aff, w: np.ndarray) -> Aff:
    """sech^2(u) = 1 - tanh^2(u): phi' = tanh'' = -2 t (1 - t^2), phi'' = tanh''' = -2 (1 - t^2)(1 - 3 t^2)."""
    t = np.tanh(u.c)
    s = 1.0 - t * t
    tr = _range(u, w).tanh()
    s_r = Interval(1.0) - tr.sq()
    curv = np.minimum((s_r * (Interval(1.0) - tr.sq() * 3.0)).mag * 2.0, 2.0)  # |tanh'''| <= 2
    return _apply(u, w, s, -2.0 * t * s, curv)


def network(net: NetworkArrays, z: np.ndarray, w: np.ndarray, jacobian: bool = True):
    """Affine forms of phi `(m, p)` and (if `jacobian`) of its Jacobian `(m, p, n)` over the boxes."""
    m, n = z.shape
    a = variable(z, w)
    J = Aff(np.broadcast_to(np.eye(n), (m, n, n)).copy(), np.zeros((m, n, n, n)), np.zeros((m, n, n))) \
        if jacobian else None
    L = len(net.Ws)
    for k, (W, b) in enumerate(zip(net.Ws, net.bs, strict=True)):
        zk = linear(W, a, w, b)
        Jz = linear(W, J, w) if jacobian else None
        if k == L - 1:
            return zk, Jz
        a = tanh(zk, w)
        if jacobian:
            s = sech2(zk, w)
            J = mul(Aff(s.c[:, :, None], s.g[:, :, None, :], s.e[:, :, None]), Jz, w)
    raise AssertionError("unreachable")


def _residual(net: NetworkArrays, z: np.ndarray, w: np.ndarray, jacobian: bool):
    """Affine forms of `r = phi - phi(0)` `(m, p)`, its Jacobian (or None), the state x, and V."""
    n = z.shape[1]
    phi, J = network(net, z, w, jacobian=jacobian)
    phi0 = forward(net, np.zeros((1, n)), np.zeros((1, n)), second=False)[0]
    r = add(phi, constant(Interval(np.broadcast_to(phi0.lo, phi.c.shape), np.broadcast_to(phi0.hi, phi.c.shape)),
                          n), w, 1.0, -1.0)
    x = variable(z, w)
    V = add(total(square(r, w), 1, w), total(square(x, w), 1, w), w, 1.0, net.eps)
    return r, J, x, V


def value_and_grad(net: NetworkArrays, z: np.ndarray, w: np.ndarray, grad: bool = True):
    """Affine forms of V `(m,)` and (if `grad`) grad V `(m, n)` over the boxes."""
    r, J, x, V = _residual(net, z, w, jacobian=grad)
    if not grad:
        return V, None
    rJ = mul(Aff(r.c[:, :, None], r.g[:, :, None, :], r.e[:, :, None]), J, w)       # r_p J_pi
    G = add(total(rJ, 1, w), x, w, 2.0, 2.0 * net.eps)
    return V, G


def field(system, lo: np.ndarray, hi: np.ndarray, z: np.ndarray, w: np.ndarray) -> Aff:
    """Affine form of f over the boxes: `f(z) + Df(z) d` plus the smaller of the Taylor (D2f) and the
    mean-value (Df over the box) remainders."""
    f0 = Interval(*system.f_interval(z, z))
    J0 = Interval(*system.jacobian_interval(z, z))
    Jb = Interval(*system.jacobian_interval(lo, hi))
    c = 0.5 * (f0.lo + f0.hi)
    g = 0.5 * (J0.lo + J0.hi)                                      # [k, i, j] = d f_i / d x_j
    base = np.maximum(f0.hi - c, c - f0.lo) + _mag_slack(c)
    mv = np.einsum("kij,kj->ki", np.maximum(np.abs(Jb.lo - g), np.abs(Jb.hi - g)), w)
    e = mv
    if system.twice_differentiable:
        Hl, Hh = system.hessian_interval(lo, hi)
        H = np.maximum(np.abs(Hl), np.abs(Hh))                     # [k, i, j, l]
        jr = np.einsum("kij,kj->ki", np.maximum(J0.hi - g, g - J0.lo), w)
        e = np.minimum(mv, jr + 0.5 * np.einsum("kijl,kj,kl->ki", H, w, w))
    return Aff(c, g, (base + e + 8 * _EPS * _span(g, w)) * _GROW + _TINY)


def quadratic_form(P: np.ndarray, centre: np.ndarray | None, z: np.ndarray, w: np.ndarray) -> Aff:
    """Affine form of `q(x) = (x - centre)^T P (x - centre)`: `q(z) + 2 P (z - centre) . d + d^T P d`."""
    y = z if centre is None else z - centre
    Py = y @ P
    c = np.einsum("mi,mi->m", y, Py)
    g = 2.0 * Py
    n = z.shape[1]
    e = np.einsum("mi,ij,mj->m", w, np.abs(P), w) + (2 * n + 8) * _EPS * (
        np.einsum("mi,ij,mj->m", np.abs(y), np.abs(P), np.abs(y)) + 2 * _span(np.abs(y) @ np.abs(P), w))
    return Aff(c, g, e * _GROW + _TINY)


def exclusion_form(E, z: np.ndarray, w: np.ndarray) -> Aff:
    """Affine form of `s_E = q - c_E` (`>= 0` outside E) for a QuadraticSublevel or Ball E."""
    from certroa.regions import Ball

    if isinstance(E, Ball):
        q, cE = quadratic_form(np.eye(z.shape[1]), np.asarray(E.center, float), z, w), float(E.radius) ** 2
    else:
        q, cE = quadratic_form(np.asarray(E.P, float), None, z, w), float(E.c)
    return Aff(q.c - cE, q.g, (q.e + 8 * _EPS * (np.abs(q.c) + cE)) * _GROW + _TINY)


def lie_upper(net: NetworkArrays, system, lo: np.ndarray, hi: np.ndarray, level: float | None = None,
              exclude=None) -> np.ndarray:
    """`(m,)` guaranteed upper bounds of `Vdot` over each box, or (with `level` / `exclude`) over the part of the
    box inside `{V <= level}` and outside E, by the multiplier bound `sup (Vdot + sum_k l_k s_k)`, `l_k >= 0`,
    `s_k >= 0` on that part (`level - V`, `q - c_E`; see `bounds.multiplier_upper`)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    z = 0.5 * (lo + hi)
    w = np.maximum(hi - z, z - lo) * _GROW
    V, G = value_and_grad(net, z, w)
    Vd = total(mul(G, field(system, lo, hi, z, w), w), 1, w)
    best = Vd.upper(w)
    terms = []
    if level is not None:
        terms.append(Aff(float(level) - V.c, -V.g, (V.e + 8 * _EPS * (abs(float(level)) + np.abs(V.c))) * _GROW))
    if exclude is not None:
        terms.append(exclusion_form(exclude, z, w))
    for lams in multiplier_candidates(Vd.g, [t.g for t in terms], w):
        c, g, e = Vd.c.copy(), Vd.g.copy(), Vd.e.copy()
        mag = np.abs(Vd.c) + _span(Vd.g, w)
        for lam, t in zip(lams, terms, strict=True):
            c = c + lam * t.c
            g = g + lam[:, None] * t.g
            e = e + lam * t.e
            mag = mag + lam * (np.abs(t.c) + _span(t.g, w))
        best = np.minimum(best, Aff(c, g, (e + 16 * _EPS * mag) * _GROW).upper(w))
    return best


def value_bounds(net: NetworkArrays, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`(m,)` guaranteed `(inf, sup)` of V over each box from its affine form (no Jacobian needed)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    z = 0.5 * (lo + hi)
    w = np.maximum(hi - z, z - lo) * _GROW
    r, _, _, V = _residual(net, z, w, jacobian=False)
    # natural lower bound: each r_p stays in [c - rho, c + rho], so r_p^2 >= (|c| - rho)_+^2; same for x
    far = np.maximum(np.abs(r.c) - (r.spread(w) + r.e), 0.0)
    near = np.maximum(np.abs(z) - w, 0.0)
    natural = (np.sum(far * far, 1) + net.eps * np.sum(near * near, 1)) * (1 - 1e-13)
    return np.maximum(V.lower(w), natural), V.upper(w)
