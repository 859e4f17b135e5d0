"""The Lohner set (doubleton) `x in xhat + C r0 + (1/2) Q[r0, r0] + B r`: a point, float matrices / a float
tensor and two interval vectors.

For m boxes: `xhat` `(m, n)`; `C` `(m, n, n)` the float flow Jacobian carried from the start, applied to the
initial box offsets `r0` (`(m, n)` lo/hi, never re-wrapped); `Q` `(m, n, n, n)` (or None: zero) the float second
derivative of the flow in the initial state, `Q[r0, r0]_i = sum_jk Q_ijk r0_j r0_k`; `B` `(m, n, n)` a
well-conditioned basis and `r` (`(m, n)` lo/hi) the accumulated local errors.  The image of the initial box up to
second order is `C r0 + Q[r0, r0] / 2` exactly, so the wrapping effect touches only the small error part `B r`
(Lohner 1987; the "doubleton" of CAPD, Kapela et al. 2021; the quadratic term as in the C^2 Lohner algorithm of
Zgliczynski and the second-order Taylor models of Berz & Makino).  For every initial state x0 of the box,
`phi(t, x0) = xhat + C r0(x0) + Q[r0(x0), r0(x0)] / 2 + B r` for some r in the box `[r_lo, r_hi]`, with
`r0(x0) = x0 - xhat(0)`.  Optionally (`rho`, `Wi`) a second error part, the ball `{W^-1 y : |y|_2 <= rho}` of
a fixed norm `|W e|_2` (`step2.py`: near a stable equilibrium the flow contracts in that norm, where boxes of
errors would wrap), is added: `x in ... + B r + W^-1 y`.  The matrices are exact float data; every product with
an interval vector is outward rounded (`rigorous.py`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certroa.certificates.flow import rigorous as rg
from certroa.systems.interval import Interval, round_up

_up = round_up  # short name for the formulas below


@dataclass
class LohnerSet:
    xhat: np.ndarray
    C: np.ndarray
    r0_lo: np.ndarray
    r0_hi: np.ndarray
    B: np.ndarray
    r_lo: np.ndarray
    r_hi: np.ndarray
    Q: np.ndarray | None = None
    rho: np.ndarray | None = None
    Wi: np.ndarray | None = None

    @classmethod
    def from_boxes(cls, lo: np.ndarray, hi: np.ndarray) -> "LohnerSet":
        """The boxes `[lo, hi]` `(m, n)`: `xhat` their float midpoints, `C = B = I`, `r0` the rounded offsets,
        `r = 0`."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        m, n = lo.shape
        xhat = 0.5 * (lo + hi)
        a, b = Interval(lo) - Interval(xhat), Interval(hi) - Interval(xhat)
        eye = np.broadcast_to(np.eye(n), (m, n, n))
        return cls(xhat, eye.copy(), a.lo, b.hi, eye.copy(), np.zeros((m, n)), np.zeros((m, n)))

    @property
    def m(self) -> int:
        return self.xhat.shape[0]

    def r0_midrad(self):
        return rg.midrad(Interval(self.r0_lo, self.r0_hi))

    def r_midrad(self):
        return rg.midrad(Interval(self.r_lo, self.r_hi))

    def ball_box(self, R: np.ndarray | None = None) -> np.ndarray:
        """`(m, k)` componentwise bound of `|R e|` over the ball part `e = W^-1 y`, `|y|_2 <= rho` (zero if none):
        `rho |row_i(R W^-1)|_2`."""
        k = self.n if R is None else np.shape(R)[-2]
        if self.rho is None:
            return np.zeros((self.m, k))
        if R is None:
            rows = rg.norm2_up(np.abs(self.Wi))[None, :]
        else:
            c, r = rg.matmul(np.broadcast_to(R, (self.m,) + np.shape(R)[-2:]), None,
                             np.broadcast_to(self.Wi, (self.m,) + self.Wi.shape), None)
            rows = rg.norm2_up(np.abs(c) + r)
        return _up(self.rho[:, None] * rows * (1.0 + 2.0 * rg.U)) + rg.TINY

    @property
    def n(self) -> int:
        return self.xhat.shape[1]

    def q_midrad(self) -> tuple[np.ndarray, np.ndarray]:
        """`(c, r)` `(m, n)` enclosing `Q[r0, r0] / 2` over the box of r0 (zero when Q is None)."""
        if self.Q is None:
            z = np.zeros_like(self.xhat)
            return z, z
        if getattr(self, "_q", None) is None or self._q[0] is not self.Q:   # cached: hull and entry tests reuse it
            self._q = (self.Q, rg.quadratic(self.Q, *self.r0_midrad()))
        return self._q[1]

    def image(self, R: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """`(c, r)` enclosing `R (C r0 + Q[r0, r0] / 2 + B r)` over the set (R `(k, n)` or `(m, k, n)` float;
        None: identity)."""
        C, B = self.C, self.B
        qc, qr = self.q_midrad()
        if R is not None:
            Rb = np.broadcast_to(R, (self.m,) + np.shape(R)[-2:])
            C, Cr = rg.matmul(Rb, None, C, None)
            B, Br = rg.matmul(Rb, None, B, None)
            q = rg.matvec(Rb, None, qc, qr) if self.Q is not None else None
        else:
            Cr = Br = None
            q = (qc, qr) if self.Q is not None else None
        a = rg.matvec(C, Cr, *self.r0_midrad())
        b = rg.matvec(B, Br, *self.r_midrad())
        out = rg.add(*a, *b)
        out = rg.add(*out, *q) if q is not None else out
        if self.rho is not None:
            out = rg.add(*out, np.zeros_like(out[0]), self.ball_box(R))
        return out

    def hull(self) -> Interval:
        """Outward-rounded box hull `(m, n)` of the set."""
        return Interval(self.xhat) + rg.to_interval(*self.image())

    def take(self, idx) -> "LohnerSet":
        out = LohnerSet(self.xhat[idx], self.C[idx], self.r0_lo[idx], self.r0_hi[idx], self.B[idx],
                        self.r_lo[idx], self.r_hi[idx], None if self.Q is None else self.Q[idx],
                        None if self.rho is None else self.rho[idx], self.Wi)
        q = getattr(self, "_q", None)
        if q is not None and q[0] is self.Q and out.Q is not None:
            # the enclosure of Q[r0, r0] / 2 is computed per set (row by row), so the rows of the cached one are
            # the enclosure of the rows taken: the entry tests after `hull` need not compute it again
            out._q = (out.Q, (q[1][0][idx], q[1][1][idx]))
        return out

    def put(self, idx, o: "LohnerSet") -> None:
        self._q = None
        self.xhat[idx], self.C[idx], self.r0_lo[idx], self.r0_hi[idx] = o.xhat, o.C, o.r0_lo, o.r0_hi
        self.B[idx], self.r_lo[idx], self.r_hi[idx] = o.B, o.r_lo, o.r_hi
        if o.Q is not None:
            if self.Q is None:
                self.Q = np.zeros(self.C.shape + (self.C.shape[-1],))
            self.Q[idx] = o.Q
        if o.rho is not None:
            if self.rho is None:
                self.rho, self.Wi = np.zeros(self.m), o.Wi
            self.rho[idx] = o.rho
