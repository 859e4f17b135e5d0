"""Taylor coefficients of the flow and their Jacobians, from the one CasADi graph of the system.

With `f^[0](x) = x`, `f^[1] = f` and `f^[j] = (1/j) (D f^[j-1]) f`, the solution through x is
`x(t + h) = sum_{j<p} h^j f^[j](x(t)) + h^p f^[p](x(t + theta h))` (componentwise Lagrange remainder,
`theta in [0, 1]`; needs f in C^p).  The coefficients and `D f^[j]` are built symbolically with CasADi and replayed
with outward-rounded `Interval` arithmetic by `certroa.systems.tape.Tape`.

A field written with `fabs` (`System.twice_differentiable` False) is only Lipschitz: CasADi would differentiate
`fabs` to `sign` and `sign` to 0, so every `f^[j]`, `j >= 2`, and its remainder would be wrong.  Such fields are
refused for `order >= 2`; `order = 1` (the interval Euler step `x(t + h) in x(t) + h f(Y)`, which needs only
continuity) is allowed and uses no derivative at all.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from certroa.errors import ModelError
from certroa.systems.interval import Interval
from certroa.systems.tape import Tape


class TaylorTapes:
    """Tapes of `f`, `f^[1..p-1]` (point part), `f^[p]` (remainder) and `D f^[1..p-1]` for order p.

    Args:
        system: the `System` (its `x_sym`, `f_expr`).
        order: Taylor order p >= 1.

    Holds only tapes (plain instruction lists), so it pickles to executor workers.
    """

    def __init__(self, system, order: int):
        if ca.OP_SIGN in Tape(system.x_sym, system.f_expr).ops:
            raise ModelError(f"{system.name}: the vector field uses sign(), so it is discontinuous; validated "
                             "integration needs a continuous field (fabs is fine with order = 1)")
        if order >= 2 and not system.twice_differentiable:
            raise ModelError(f"{system.name}: the vector field uses fabs, so it is only Lipschitz and the Taylor "
                             f"remainder of order {order} is not available; use FlowSettings(order=1) (interval "
                             "Euler steps, no derivatives) or write f with smooth operations")
        x, f = system.x_sym, system.f_expr
        self.n, self.order = system.n, int(order)
        coeffs = [f]
        for j in range(2, order + 1):
            coeffs.append(ca.mtimes(ca.jacobian(coeffs[-1], x), f) / j)
        self.field = Tape(x, f)
        self.rem = Tape(x, coeffs[-1]) if order >= 2 else self.field
        self.point = Tape(x, ca.vertcat(*coeffs[:-1])) if order >= 2 else None
        self.jac = Tape(x, ca.vertcat(*[ca.jacobian(c, x) for c in coeffs[:-1]])) if order >= 2 else None

    def f(self, box: Interval) -> Interval:
        """Enclosure of f over the boxes `(m, n)`."""
        return Interval(*self.field.interval(box.lo, box.hi))

    def top(self, box: Interval) -> Interval:
        """Enclosure of `f^[p]` over the boxes `(m, n)`."""
        return Interval(*self.rem.interval(box.lo, box.hi))

    def low(self, x: np.ndarray) -> Interval:
        """Enclosures of `f^[1..p-1]` at the points x `(m, n)`: `(m, p-1, n)`."""
        m = x.shape[0]
        lo, hi = self.point.interval(x, x)
        return Interval(lo.reshape(m, self.order - 1, self.n), hi.reshape(m, self.order - 1, self.n))

    def jacobians(self, box: Interval) -> Interval:
        """Enclosures of `D f^[1..p-1]` over the boxes: `(m, p-1, n, n)`, `[k, j, a, b] = d f^[j+1]_a / d x_b`."""
        m = box.lo.shape[0]
        lo, hi = self.jac.interval(box.lo, box.hi)
        shape = (m, self.order - 1, self.n, self.n)
        return Interval(lo.reshape(shape), hi.reshape(shape))
