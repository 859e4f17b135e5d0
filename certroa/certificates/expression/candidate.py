"""`ExpressionCandidate`: any C^2 function V given as a CasADi SX expression, behind the `Candidate` contract.

Every bound is an interval replay of a CasADi graph (`certroa.systems.tape.Tape(...).interval`, outward
rounded): of V, grad V, Hess V and of the Lie derivative `g = grad V . f` with its gradient and Hessian.
Over a cell with centre z and half-widths h (`x = z + d`, `|d_i| <= h_i`):

    value:  V(x) in V([box])  ∩  V(z) + [grad V]([box]) . [-h, h]                 (natural ∩ mean-value form)
    Lie:    sup g <= min( g([box])_hi,                                               (natural extension)
                          g_hi(z) + |grad g(z)| . h + q(h, [Hess g]([box])) / 2 )    (Taylor form, Lagrange rest)
    with    q(h, H) = sum_i max(H_ii,hi, 0) h_i^2 + sum_{i != j} |H_ij|_max h_i h_j  >=  d^T H d  for every H in [H].

With a level c the Taylor form is also taken of `u = g + l (c - V)`, `l >= 0` (`u >= g` on `{V <= c}`, the only
part of the cell the verifier's claim needs): `grad u = grad g - l grad V`, `Hess u = Hess g - l Hess V`, all
combined by interval arithmetic; l is the least-squares choice that cancels the slope `grad g(z) - l grad V(z)`
(any l >= 0 is sound); the smallest bound is kept.  Round-off of the final float sums: relative `1e-12`.

The verifier's Lipschitz fallback (`g(z) + L_g r`) is switched off in `bounds_and_lie` (`hess_sup = inf`):
it reads grad V at the centre in float64, whose error for a large expression is not bounded by the verifier's
relative slack; the Taylor form above is rigorous and O(h^2).  `cell_bounds` itself still returns the
rigorous sups of `||grad V||_2` and `||Hess V||_2` (spectral, through `|Hess V|_max`).
A field that is only Lipschitz (`fabs`, `System.twice_differentiable` False) gets the natural bound only.
"""

from __future__ import annotations

from functools import cached_property

import casadi as ca
import numpy as np

from certroa.certificates.candidate import Candidate, CellBounds
from certroa.certificates.expression.region import expression_identity
from certroa.certificates.expression.source import VSource, as_expression
from certroa.errors import ConfigError
from certroa.systems.bounds import spectral_upper
from certroa.systems.interval import Interval
from certroa.systems.symbolic import SYMBOLIC_LOCK
from certroa.systems.tape import Tape

_SUM = 1e-12


def _point(t: Tape, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rigorous enclosure of the tape's output at the points Z (degenerate boxes); flattened `(m, k)`."""
    a, b = t.interval(Z, Z)
    return a.reshape(Z.shape[0], -1), b.reshape(Z.shape[0], -1)


def quad_bound(h: np.ndarray, Hlo: np.ndarray, Hhi: np.ndarray) -> np.ndarray:
    """`(m,)` upper bound of `d^T H d` over `|d| <= h` (`(m, n)`) and `H` in `[Hlo, Hhi]` (`(m, n, n)`):
    `sum_i max(H_ii, 0) h_i^2 + sum_{i != j} |H_ij| h_i h_j` (a negative diagonal only lowers `d^T H d`)."""
    n = h.shape[1]
    off = ~np.eye(n, dtype=bool)
    Hm = np.where(off, np.maximum(np.abs(Hlo), np.abs(Hhi)), np.maximum(Hhi, 0.0))
    return np.einsum("mi,mij,mj->m", h, Hm, h)


class ExpressionCandidate(Candidate):
    """A Lyapunov candidate from any scalar SX expression of `system.x_sym` (module docstring).

    Args:
        system: the `System` whose state symbol V is written in (and whose f the Lie bounds use).
        V: SX expression, callable of the SX state, or formula string over `x1..xn` (`source.as_expression`).
        second_order: use the Taylor-form Lie bound (needs a twice-differentiable f); else the natural one only.
        multiplier: also the level multiplier `g + l (c - V)`.
    """

    def __init__(self, system, V: VSource, second_order: bool = True, multiplier: bool = True):
        self.system, self.n = system, system.n
        self.expr, self.formula = as_expression(system, V)
        self.second_order, self.multiplier = bool(second_order), bool(multiplier)
        self._x = system.x_sym

    def identity(self) -> dict:
        """`{"type": "expression", "digest", "formula"}` (`expression.region.expression_identity`)."""
        return expression_identity(self._x, self.expr, self.formula)

    # -- tapes (built lazily: the Hessian of g of a large V takes a moment) --------------------------------
    @cached_property
    def _grad_expr(self):
        with SYMBOLIC_LOCK:
            return ca.gradient(self.expr, self._x)

    @cached_property
    def _hess_expr(self):
        with SYMBOLIC_LOCK:
            return ca.hessian(self.expr, self._x)[0]

    @cached_property
    def _t_v(self) -> Tape:
        with SYMBOLIC_LOCK:
            return Tape(self._x, self.expr)

    @cached_property
    def _t_vg(self) -> Tape:
        grad = self._grad_expr  # cached properties before the lock (`certroa.systems.symbolic`)
        with SYMBOLIC_LOCK:
            return Tape(self._x, ca.vertcat(self.expr, grad))

    @cached_property
    def _t_vgh(self) -> Tape:
        grad, hess = self._grad_expr, self._hess_expr
        with SYMBOLIC_LOCK:
            return Tape(self._x, ca.vertcat(self.expr, grad, ca.vec(hess)))

    def _lie_tapes(self, system):
        """`(natural g, [g, grad g, V, grad V] at centres, [Hess g, Hess V] over boxes)` for this system."""
        if system.n != self.n or not ca.is_equal(system.x_sym, self._x, 1):
            raise ConfigError("ExpressionCandidate: V is written in another system's state symbol; build the "
                              "candidate from the system it is verified on")
        cache = self.__dict__.setdefault("_lie_cache", {})
        if id(system) not in cache:
            # cached properties first, then the expressions under the lock (`certroa.systems.symbolic`)
            second = self.second_order and system.twice_differentiable
            grad, hess = self._grad_expr, (self._hess_expr if second else None)
            with SYMBOLIC_LOCK:
                g = ca.dot(grad, system.f_expr)
                t_g = Tape(self._x, g)
                t1 = t2 = None
                if second:
                    t1 = Tape(self._x, ca.vertcat(g, ca.gradient(g, self._x), self.expr, grad))
                    t2 = Tape(self._x, ca.vertcat(ca.vec(ca.hessian(g, self._x)[0]), ca.vec(hess)))
                cache[id(system)] = (system, t_g, t1, t2)  # the system is kept so its id cannot be reused
        return cache[id(system)][1:]

    # -- point evaluations -------------------------------------------------------------------------------
    def value(self, X):
        return self._t_v.numpy(np.asarray(X, dtype=np.float64)).reshape(-1)

    def grad(self, X):
        X = np.asarray(X, dtype=np.float64)
        return self._t_vg.numpy(X).reshape(X.shape[0], -1)[:, 1:]

    def lie(self, system, X):
        X = np.asarray(X, dtype=np.float64)
        return self._lie_tapes(system)[0].numpy(X).reshape(-1)

    def lie_enclosure(self, system, X) -> tuple[np.ndarray, np.ndarray]:
        """Rigorous `(lo, hi)` `(m,)` of `g = grad V . f` at the states X (interval replay at points)."""
        a, b = _point(self._lie_tapes(system)[0], np.asarray(X, dtype=np.float64))
        return a[:, 0], b[:, 0]

    def value_enclosure(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Rigorous `(lo, hi)` `(m,)` of V at the states X."""
        a, b = _point(self._t_v, np.asarray(X, dtype=np.float64))
        return a[:, 0], b[:, 0]

    # -- cell bounds -------------------------------------------------------------------------------------
    def value_bounds(self, lo, hi):
        lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
        m, n = lo.shape
        a, b = self._t_vg.interval(lo, hi)
        a, b = a.reshape(m, -1), b.reshape(m, -1)
        return self._mean_value(lo, hi, a[:, 0], b[:, 0], a[:, 1:], b[:, 1:])

    def _mean_value(self, lo, hi, v_lo, v_hi, g_lo, g_hi):
        """Natural `[v_lo, v_hi]` intersected with `V(z) + [grad V] . [-h, h]`."""
        z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        vz_lo, vz_hi = _point(self._t_v, z)
        spread = np.sum(np.maximum(np.abs(g_lo), np.abs(g_hi)) * h, 1)
        spread = spread * (1 + _SUM) + _SUM * np.abs(vz_hi[:, 0]) + 1e-300
        return np.fmax(v_lo, vz_lo[:, 0] - spread), np.fmin(v_hi, vz_hi[:, 0] + spread)

    def cell_bounds(self, lo, hi) -> CellBounds:
        lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
        m, n = lo.shape
        a, b = self._t_vgh.interval(lo, hi)
        a, b = a.reshape(m, -1), b.reshape(m, -1)
        v_lo, v_hi = self._mean_value(lo, hi, a[:, 0], b[:, 0], a[:, 1:n + 1], b[:, 1:n + 1])
        gmag = np.maximum(np.abs(a[:, 1:n + 1]), np.abs(b[:, 1:n + 1]))
        grad_sup = np.linalg.norm(gmag, axis=1) * (1 + _SUM)
        hmag = np.maximum(np.abs(a[:, n + 1:]), np.abs(b[:, n + 1:])).reshape(m, n, n)
        return CellBounds(v_lo, v_hi, grad_sup, spectral_upper(hmag))

    def bounds_and_lie(self, system, lo, hi, level=None, exclude=None, lie: bool = True):
        """The direct Lie bound and, for the verifier, `hess_sup = inf` (no Lipschitz fallback: module docstring);
        `grad_sup` is computed only when the system carries a field error (`field_rel_error`), else inf."""
        lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
        m = lo.shape[0]
        inf = np.full(m, np.inf)
        grad_sup = inf
        if float(system.meta.get("field_rel_error", 0.0)) > 0:
            grad_sup = self.cell_bounds(lo, hi).grad_sup
        cb = CellBounds(-inf, inf, grad_sup, inf)
        return cb, (self.lie_upper(system, lo, hi, level, exclude) if lie else None)

    def lie_upper(self, system, lo, hi, level=None, exclude=None):
        """`(m,)` rigorous upper bounds of `grad V . f` over each box (on `{V <= level}` if given)."""
        lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
        t_g, t1, t2 = self._lie_tapes(system)
        out = t_g.interval(lo, hi)[1].reshape(-1)
        if t1 is not None:
            out = np.fmin(out, self._taylor_upper(t1, t2, lo, hi, level))
        return out

    def _taylor_upper(self, t1: Tape, t2: Tape, lo, hi, level):
        """Second-order Taylor form of g, and of `g + l (c - V)` with a level (module docstring)."""
        m, n = lo.shape
        z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        a, b = _point(t1, z)
        g = Interval(a[:, 0], b[:, 0])
        dg = Interval(a[:, 1:n + 1], b[:, 1:n + 1])
        Hl, Hh = t2.interval(lo, hi)
        Hl, Hh = Hl.reshape(m, -1), Hh.reshape(m, -1)
        Hg = Interval(Hl[:, :n * n].reshape(m, n, n), Hh[:, :n * n].reshape(m, n, n))
        out = self._form(g, dg, Hg, h)
        if level is None or not self.multiplier:
            return out
        V = Interval(a[:, n + 1], b[:, n + 1])
        dV = Interval(a[:, n + 2:], b[:, n + 2:])
        HV = Interval(Hl[:, n * n:].reshape(m, n, n), Hh[:, n * n:].reshape(m, n, n))
        gm, gv, h2 = 0.5 * (dg.lo + dg.hi), 0.5 * (dV.lo + dV.hi), h * h
        lam = np.maximum(0.0, np.sum(h2 * gm * gv, 1) / (np.sum(h2 * gv * gv, 1) + 1e-300))
        L = Interval(lam)
        u = g + L * (Interval(float(level)) - V)
        du = dg - Interval(lam[:, None]) * dV
        Hu = Hg - Interval(lam[:, None, None]) * HV
        return np.fmin(out, self._form(u, du, Hu, h))

    def _form(self, g: Interval, dg: Interval, H: Interval, h: np.ndarray) -> np.ndarray:
        """`g_hi + |dg| . h + q(h, H) / 2`, rounded up (module docstring)."""
        lin = np.sum(dg.mag * h, 1)
        quad = 0.5 * self._quadratic_term(h, H)
        return g.hi + (lin + quad) * (1 + _SUM) + _SUM * np.abs(g.hi) + 1e-300

    def _quadratic_term(self, h: np.ndarray, H: Interval) -> np.ndarray:
        """Upper bound of `d^T H d` over the cell (`quad_bound`): the Lagrange remainder of the Taylor form."""
        return quad_bound(h, H.lo, H.hi)
