"""Exact references for the Taylor tapes of the flow (`taylor.py`): a system whose Taylor coefficients are known
in closed form, checked with exact rationals (`fractions`) at points and over boxes.

System: `x1' = x1^2`, `x2' = x1 x2`, whose flow is `x(t) = x / (1 - t x1)`, so the Taylor coefficients are
`f^[j](x) = (x1^(j+1), x1^j x2)` for every j >= 1.  Hence, with `S = sum_{1<=j<p}`,

    point = x + S h^j f^[j],   jac = [[1 + S (j+1) h^j x1^j, 0], [S j h^j x1^(j-1) x2, 1 + S h^j x1^j]],
    hess[1] = [[S (j+1) j h^j x1^(j-1), 0], [0, 0]],
    hess[2] = [[S j (j-1) h^j x1^(j-2) x2, S j h^j x1^(j-1)], [S j h^j x1^(j-1), 0]],
    rem = h^p (y1^(p+1), y1^p y2).

The two components differ (order, index and transposition errors show), every entry is increasing in x1, x2 > 0
(the exact range over a positive box is spanned by its two extreme corners), each box has its own step h, and the
enclosures must hold the exact values AND be tight (1e-12 relative): a dropped, shifted or mis-ordered term of the
series changes a value by far more.  Issue #20: kills the mutation gate's survivors in `taylor.py`.
"""

from fractions import Fraction as F

import casadi as ca
import numpy as np
import pytest

from certroa.certificates.flow import TaylorTapes
from certroa.errors import ModelError
from certroa.systems import generic
from certroa.systems.interval import Interval

TOL = 1e-12


class Field:
    """The parts of a `System` that `TaylorTapes` reads.  A `System` itself refuses both fields used here: it needs
    a stable equilibrium at 0 (the quadratic flow's linearisation there is zero) and a continuous field (sign);
    `TaylorTapes` must still refuse a discontinuous field handed to it by another route."""

    def __init__(self, field, name, twice_differentiable=True):
        self.n, self.name, self.twice_differentiable = 2, name, twice_differentiable
        self.x_sym = ca.SX.sym("x", 2)
        self.f_expr = field(self.x_sym)


def quadratic_flow():
    return Field(lambda x: ca.vertcat(x[0] ** 2, x[0] * x[1]), "quadratic_flow")


def exact(x1, x2, h, p):
    """Exact (point, jac, hess, rem-at-the-same-point) of the module docstring for rational x1, x2, h."""
    js = range(1, p)
    point = [x1 + sum((h**j * x1 ** (j + 1) for j in js), F(0)), x2 + sum((h**j * x1**j * x2 for j in js), F(0))]
    jac = [[1 + sum(((j + 1) * h**j * x1**j for j in js), F(0)), F(0)],
           [sum((j * h**j * x1 ** (j - 1) * x2 for j in js), F(0)), 1 + sum((h**j * x1**j for j in js), F(0))]]
    off = sum((j * h**j * x1 ** (j - 1) for j in js), F(0))
    hess = [[[sum(((j + 1) * j * h**j * x1 ** (j - 1) for j in js), F(0)), F(0)], [F(0), F(0)]],
            [[sum((j * (j - 1) * h**j * x1 ** (j - 2) * x2 for j in js if j >= 2), F(0)), off], [off, F(0)]]]
    rem = [h**p * x1 ** (p + 1), h**p * x1**p * x2]
    return np.array(point, object), np.array(jac, object), np.array(hess, object), np.array(rem, object)


def assert_tight(iv_lo, iv_hi, lo_exact, hi_exact):
    """`[iv_lo, iv_hi]` holds `[lo_exact, hi_exact]` exactly and is at most TOL (relative) wider."""
    for a, b, el, eh in zip(np.ravel(iv_lo), np.ravel(iv_hi), np.ravel(lo_exact), np.ravel(hi_exact), strict=True):
        assert F(float(a)) <= el and eh <= F(float(b)), (a, b, float(el), float(eh))
        scale = 1 + max(abs(float(el)), abs(float(eh)))
        assert float(b) - float(eh) <= TOL * scale and float(el) - float(a) <= TOL * scale, (a, b, el, eh)


# three boxes, each with its own step (positive states: every entry is increasing in both)
LO = np.array([[0.3, 0.7], [0.11, 1.3], [0.45, 0.2]])
HI = LO + np.array([[0.01, 0.02], [0.0, 0.0], [0.03, 0.001]])
H = np.array([0.1, 0.37, 0.05])


@pytest.mark.parametrize("backend", ["c", "numpy"])
@pytest.mark.parametrize("order", [2, 3, 5])
def test_taylor_tapes_match_the_closed_form_coefficients(order, backend):
    tapes = TaylorTapes(quadratic_flow(), order, backend, second=True)
    assert tapes.order == order and tapes.n == 2 and tapes.second and tapes.backend == backend
    box = Interval(LO, HI)
    pt, jac, hess, rem = (tapes.point(LO, H), tapes.jacobian(box, H), tapes.hessian(box, H), tapes.remainder(box, H))
    assert pt.lo.shape == (3, 2) and jac.lo.shape == (3, 2, 2) and hess.lo.shape == (3, 2, 2, 2)
    assert rem.lo.shape == (3, 2)
    fld = tapes.f(box)
    for k in range(3):
        x_lo, x_hi, h = [F(float(v)) for v in LO[k]], [F(float(v)) for v in HI[k]], F(float(H[k]))
        e_lo, e_hi = exact(*x_lo, h, order), exact(*x_hi, h, order)
        assert_tight(pt.lo[k], pt.hi[k], e_lo[0], e_lo[0])          # point: at the box's lower corner x = LO
        assert_tight(jac.lo[k], jac.hi[k], e_lo[1], e_hi[1])        # over the box: the two extreme corners
        assert_tight(hess.lo[k], hess.hi[k], e_lo[2], e_hi[2])
        assert_tight(rem.lo[k], rem.hi[k], e_lo[3], e_hi[3])
        assert_tight(fld.lo[k], fld.hi[k], [x_lo[0] ** 2, x_lo[0] * x_lo[1]], [x_hi[0] ** 2, x_hi[0] * x_hi[1]])


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_order_one_is_the_euler_remainder(backend):
    """p = 1: `rem(y, h) = h f(y)`, no point / jac tapes."""
    tapes = TaylorTapes(quadratic_flow(), 1, backend)
    assert set(tapes.instructions) == {"field", "rem"} and not tapes.second
    rem = tapes.remainder(Interval(LO, HI), H)
    for k in range(3):
        x_lo, x_hi, h = [F(float(v)) for v in LO[k]], [F(float(v)) for v in HI[k]], F(float(H[k]))
        assert_tight(rem.lo[k], rem.hi[k], [h * x_lo[0] ** 2, h * x_lo[0] * x_lo[1]],
                     [h * x_hi[0] ** 2, h * x_hi[0] * x_hi[1]])


def test_instructions_count_every_tape():
    tapes = TaylorTapes(quadratic_flow(), 3, "numpy", second=True)
    counts = tapes.instructions
    assert set(counts) == {"field", "rem", "point", "jac", "hess"}
    assert all(isinstance(v, int) and v > 0 for v in counts.values())
    assert set(TaylorTapes(quadratic_flow(), 3, "numpy").instructions) == {"field", "rem", "point", "jac"}


def test_non_smooth_fields_are_refused_where_the_series_is_wrong():
    kinked = generic(lambda x: ca.vertcat(-x[0] + ca.fabs(x[1]), -x[1]), 2, name="kinked")
    with pytest.raises(ModelError, match=r"kinked: the vector field uses fabs, so it is only Lipschitz and the Taylor "
                       r"remainder of order 2 is not available; use FlowSettings\(order=1\) \(interval Euler steps, "
                       r"no derivatives\) or write f with smooth operations"):
        TaylorTapes(kinked, 2)
    assert TaylorTapes(kinked, 1).order == 1                              # interval Euler needs continuity only
    jump = Field(lambda x: ca.vertcat(-x[0] - 0.1 * ca.sign(x[1]), -x[1]), "jump")
    with pytest.raises(ModelError, match=r"jump: the vector field uses sign\(\), so it is discontinuous; validated "
                       r"integration needs a continuous field \(fabs is fine with order = 1\)"):
        TaylorTapes(jump, 1)
    with pytest.raises(ModelError, match=r"^the second-order step needs Taylor order >= 2$"):
        TaylorTapes(quadratic_flow(), 1, second=True)
