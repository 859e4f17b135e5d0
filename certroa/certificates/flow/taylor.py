"""Taylor coefficients of the flow and their Jacobians, from the one CasADi graph of the system.

With `f^[0](x) = x`, `f^[1] = f` and `f^[j] = (1/j) (D f^[j-1]) f`, the solution through x is
`x(t + h) = sum_{j<p} h^j f^[j](x(t)) + h^p f^[p](x(t + theta h))` (componentwise Lagrange remainder,
`theta in [0, 1]`; needs f in C^p).  The coefficients and `D f^[j]` are built symbolically with CasADi, and the
three maps a step needs are tapes in `(x, h)`, summed in Horner form in h inside the tape:

    point(x, h) = x + sum_{1<=j<p} h^j f^[j](x),    jac(x, h) = I + sum_{1<=j<p} h^j D f^[j](x),
    rem(y, h) = h^p f^[p](y),                        field(y) = f(y),
    hess(x, h) = sum_{1<=j<p} h^j D^2 f^[j](x)       (with `second`)

(common subexpressions merged by `ca.cse`: an interval evaluated once and reused is the same enclosure as one
evaluated twice).  They are evaluated in outward-rounded interval arithmetic by the compiled interpreter of
`ctape.py`, or by the numpy replay of `certroa.systems.tape.Tape` (`backend`); h enters as the point interval
`[h, h]`, so the powers of h are enclosed too.

A field written with `fabs` (`System.twice_differentiable` False) is only Lipschitz: CasADi would differentiate
`fabs` to `sign` and `sign` to 0, so every `f^[j]`, `j >= 2`, and its remainder would be wrong.  Such fields are
refused for `order >= 2`; `order = 1` (the interval Euler step `x(t + h) in x(t) + h f(Y)`, which needs only
continuity) is allowed and uses no derivative at all.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from certroa.certificates.flow.ctape import interval_evaluator
from certroa.errors import ModelError
from certroa.systems.interval import Interval
from certroa.systems.tape import Tape


class TaylorTapes:
    """Tapes of `field`, `point`, `jac` and `rem` (module docstring) for order p.

    Args:
        system: the `System` (its `x_sym`, `f_expr`).
        order: Taylor order p >= 1 (p = 1: no `point` / `jac`; `rem(y, h) = h f(y)`).
        second: also the `hess` tape (the second-order step, `step2.py`; needs p >= 2).
        backend: "auto", "c" or "numpy" (`ctape.interval_evaluator`); `self.backend` is the one in use.

    Holds tapes (plain instruction lists) and their assembled programs, so it pickles to executor workers.
    """

    def __init__(self, system, order: int, backend: str = "auto", second: bool = False):
        if ca.OP_SIGN in Tape(system.x_sym, system.f_expr).ops:
            raise ModelError(f"{system.name}: the vector field uses sign(), so it is discontinuous; validated "
                             "integration needs a continuous field (fabs is fine with order = 1)")
        if order >= 2 and not system.twice_differentiable:
            raise ModelError(f"{system.name}: the vector field uses fabs, so it is only Lipschitz and the Taylor "
                             f"remainder of order {order} is not available; use FlowSettings(order=1) (interval "
                             "Euler steps, no derivatives) or write f with smooth operations")
        x, f = system.x_sym, system.f_expr
        self.n, self.order = system.n, int(order)
        h = ca.SX.sym("h")
        xh = ca.vertcat(x, h)
        coeffs = [f]
        for j in range(2, order + 1):
            coeffs.append(ca.mtimes(ca.jacobian(coeffs[-1], x), f) / j)
        tapes = {"field": Tape(x, ca.cse(f)), "rem": Tape(xh, ca.cse(h ** order * coeffs[-1]))}
        if order >= 2:
            point, jac = coeffs[-2], ca.jacobian(coeffs[-2], x)
            for c in reversed(coeffs[:-2]):        # Horner: c_1 + h (c_2 + h (... + h c_{p-1}))
                point, jac = c + h * point, ca.jacobian(c, x) + h * jac
            tapes["point"] = Tape(xh, ca.cse(x + h * point))
            tapes["jac"] = Tape(xh, ca.cse(ca.SX.eye(self.n) + h * jac))
            if second:
                P = h * point
                # every entry (a, b) and (b, a): the duplicate is the same CasADi node, one more output only
                full = [ca.hessian(P[i], x)[0] for i in range(self.n)]
                tapes["hess"] = Tape(xh, ca.cse(ca.vertcat(*[ca.reshape(H, 1, self.n * self.n) for H in full])))
        elif second:
            raise ModelError("the second-order step needs Taylor order >= 2")
        self.second = bool(second)
        self.eval = interval_evaluator(tapes, backend)
        self.backend = self.eval.backend

    @property
    def instructions(self) -> dict[str, int]:
        """Interval instructions per tape (the cost of one evaluation per box)."""
        return {k: len(t.code) for k, t in self.eval.tapes.items()}

    @staticmethod
    def _with_h(lo: np.ndarray, hi: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        hc = np.asarray(h, float).reshape(-1, 1)
        return np.hstack([lo, hc]), np.hstack([hi, hc])

    def f(self, box: Interval) -> Interval:
        """Enclosure of f over the boxes `(m, n)`."""
        return Interval(*self.eval.interval("field", box.lo, box.hi))

    def remainder(self, box: Interval, h: np.ndarray) -> Interval:
        """Enclosure of `h^p f^[p]` over the boxes `(m, n)`, steps h `(m,)`."""
        return Interval(*self.eval.interval("rem", *self._with_h(box.lo, box.hi, h)))

    def point(self, x: np.ndarray, h: np.ndarray) -> Interval:
        """Enclosure of `x + sum_{1<=j<p} h^j f^[j](x)` at the points x `(m, n)` (p >= 2)."""
        return Interval(*self.eval.interval("point", *self._with_h(x, x, h)))

    def jacobian(self, box: Interval, h: np.ndarray) -> Interval:
        """Enclosure of `I + sum_{1<=j<p} h^j D f^[j]` over the boxes: `(m, n, n)`, `[k, a, b] = d / d x_b` of
        component a (p >= 2)."""
        return Interval(*self.eval.interval("jac", *self._with_h(box.lo, box.hi, h)))

    def hessian(self, box: Interval, h: np.ndarray) -> Interval:
        """Enclosure of `sum_{1<=j<p} h^j D^2 f^[j]` over the boxes: `(m, n, n, n)`, `[k, i, a, b]` the second
        derivative of component i in `x_a, x_b` (symmetric in a, b; needs `second`)."""
        lo, hi = self.eval.interval("hess", *self._with_h(box.lo, box.hi, h))
        shape = (lo.shape[0], self.n, self.n, self.n)
        return Interval(lo.reshape(shape), hi.reshape(shape))
