"""The second-order validated Taylor step: the doubleton with the quadratic term `x = xhat + C r0 + Q[r0, r0]/2 + B r`.

Why: in the first-order step (`step.py`) the nonlinearity of the flow enters through the mean-value Jacobian over
the set's hull, `([S] - mid [S]) C r0`, an error of order `w^2` (w the box size) added to `B r` at every step.
Along the lightly damped, transiently expanding flows of inverter networks that error is amplified by the
local stretching and feeds back through the hull into `[S]`; measured on Case II, boxes of half-width 0.0125
blow up after 6-8 s while their true first-order image stays 0.05-0.15 wide.  Carrying the second-order term
of the flow in the initial state exactly (as in the C^2 Lohner algorithm, Zgliczynski 2002, or second-order
Taylor models, Berz & Makino 1998) leaves only third-order terms and cross terms with the small error part.

With `T(x) = x + sum_{1<=j<p} h^j f^[j](x)`, `delta = x - xhat = C r0 + q + B r`, `q = Q[r0, r0]/2`, the
second-order Taylor formula with the Lagrange remainder on the hull X (convex, holds xhat and the set) gives

    T(xhat + delta) in T(xhat) + J delta + [H][delta, delta]/2,   J = DT(xhat),  [H] = D^2 T(X),

so with `J` enclosed at the point (`J_c +- J_r`), `[H] = H_c +- H_r`, the step is

    C' = fl(J_c C),   Q' = fl(J_c Q + H_c[C, C]),   B' = QR of fl(J_c B)  (as in `step.py`),
    x(t + h) in xhat' + C' r0 + Q'[r0, r0]/2 + B' r'   with   r' = [B'^-1] ([J] B) r + [B'^-1] e,

and e (a radius) bounds the rest: the interval width of `T(xhat) + h^p f^[p](Y)` around xhat', the float
error of C' and Q' (`gamma` bounds times |r0|), `J_r |q|`, `|H_c|[|C r0|, |q + B r|]` (cross terms),
`|H_c|[|q + B r|, |q + B r|]/2` and `H_r[|delta|, |delta|]/2` (|delta| bounded by the hull around xhat): all
third order in w or linear in the small error part.  Everything is outward rounded (`rigorous.py`).
"""

from __future__ import annotations

import numpy as np

from certroa.certificates.flow import rigorous as rg
from certroa.certificates.flow.lohner import LohnerSet
from certroa.certificates.flow.step import TaylorStep
from certroa.systems.interval import Interval, _down, _up


def make_step(system, settings) -> TaylorStep:
    """The validated step of `settings` (`FlowSettings`: order, degree, backend, a-priori parameters)."""
    from certroa.certificates.flow.taylor import TaylorTapes

    tapes = TaylorTapes(system, settings.order, settings.backend, second=settings.degree == 2)
    cls = SecondOrderStep if settings.degree == 2 else TaylorStep
    return cls(tapes, settings.apriori_iters, settings.apriori_inflate)


class SecondOrderStep(TaylorStep):
    """The step above; `tapes` must be built with `second=True` (order >= 2)."""

    def __init__(self, tapes, apriori_iters: int = 3, apriori_inflate: float = 0.1):
        if not getattr(tapes, "second", False):
            raise ValueError("SecondOrderStep needs TaylorTapes(..., second=True)")
        super().__init__(tapes, apriori_iters, apriori_inflate)

    def second_order_terms(self, Hc, Hr, Cb, b, dlt) -> np.ndarray:
        """`(m, n)` bound of the parts of `[H][delta, delta] / 2` not carried in Q': the cross terms
        `H_c[C r0, q + B r]` (both orders, halved), `H_c[q + B r, q + B r] / 2` and `(H - H_c)[delta, delta] / 2`
        (its own method so that a test can drop it; production code never does)."""
        absH = np.abs(Hc)
        out = rg.form_up(absH, Cb, b)
        out = _up(out + 0.5 * rg.form_up(absH, b, b))
        return _up(out + 0.5 * rg.form_up(Hr, dlt, dlt))

    def advance(self, S: LohnerSet, X: Interval, Y: Interval, h: np.ndarray) -> tuple[LohnerSet, np.ndarray]:
        m, n = S.xhat.shape
        Q = S.Q if S.Q is not None else np.zeros((m, n, n, n))
        z = self.remainder(Y, h)
        v = self.point_part(S.xhat, h) + z
        xnew = 0.5 * (v.lo + v.hi)
        Jc, Jr = rg.midrad(self.tapes.jacobian(Interval(S.xhat), h))
        Hc, Hr = rg.midrad(self.tapes.hessian(X, h))
        r0c, r0r = S.r0_midrad()
        a0 = _up(np.abs(r0c) + r0r)                                   # |r0|
        # linear part: C' = fl(J C) and ([J] C - C') r0
        Cn, CnR = rg.matmul(Jc, Jr, S.C, None)
        # quadratic part: Q' = fl(J_c Q + H_c[C, C]) and its error (the J_r |q| part is added below)
        JQ, JQr = rg.matmul(Jc, None, Q.reshape(m, n, n * n), None)
        Ct = np.swapaxes(S.C, -1, -2)[:, None]
        HC, HCr = rg.matmul(Hc, None, S.C[:, None], None)            # (m, n, n, n): H_i C
        CHC, CHCr = rg.matmul(Ct, None, HC, HCr)                      # C^T H_i C
        Qn, Qr = rg.add(JQ.reshape(m, n, n, n), JQr.reshape(m, n, n, n), CHC, CHCr)
        # bounds of the pieces of delta
        qc, qr = S.q_midrad() if S.Q is not None else (np.zeros((m, n)), np.zeros((m, n)))
        qb = _up(np.abs(qc) + qr)                                     # |q|
        Cb = rg.absmatvec_up(S.C, a0)                                 # |C r0|
        rc, rr = S.r_midrad()
        Bb = rg.absmatvec_up(S.B, _up(np.abs(rc) + rr))               # |B r|
        b = _up(qb + Bb)                                              # |q + B r|
        dlt = _up(np.maximum(X.hi - S.xhat, S.xhat - X.lo))           # |delta| over the hull
        terms = [rg.matvec(np.zeros_like(Cn), CnR, r0c, r0r)[1],       # ([J] C - C') r0
                 0.5 * rg.form_up(Qr, a0, a0),                        # (exact - Q')[r0, r0] / 2
                 rg.absmatvec_up(Jr, qb),                             # J_r |q|
                 self.second_order_terms(Hc, Hr, Cb, b, dlt)]
        er = terms[0]
        for t in terms[1:]:
            er = _up(er + t)
        e = rg.add(*rg.midrad(v - Interval(xnew)), np.zeros_like(er), er)
        # error part: the QR re-orthogonalisation of step.py with [J] B
        JBc, JBr = rg.matmul(Jc, Jr, S.B, None)
        Bq, Mc, Mr, perm = self._basis(JBc, S)
        JBc = np.take_along_axis(JBc, perm[:, None, :], axis=2)
        JBr = np.take_along_axis(JBr, perm[:, None, :], axis=2)
        rc, rr = (np.take_along_axis(a, perm, axis=1) for a in (rc, rr))
        Tc, Tr = rg.matmul(Mc, Mr, JBc, JBr)
        c, r = rg.add(*rg.matvec(Tc, Tr, rc, rr), *rg.matvec(Mc, Mr, *e))
        new = LohnerSet(xnew, Cn, S.r0_lo, S.r0_hi, Bq, _down(c - r), _up(c + r), Qn)
        zr = 0.5 * (z.hi - z.lo)
        return new, np.max(zr, axis=1)
