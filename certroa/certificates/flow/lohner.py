"""The Lohner set (doubleton) `x in xhat + C r0 + B r`: a point, two float matrices and two interval vectors.

For m boxes: `xhat` `(m, n)`; `C` `(m, n, n)` the float flow Jacobian carried from the start, applied to the
initial box offsets `r0` (`(m, n)` lo/hi, never re-wrapped); `B` `(m, n, n)` a well-conditioned basis and `r`
(`(m, n)` lo/hi) the accumulated local errors.  The first-order image of the initial box is the parallelepiped
`C r0` exactly, so the wrapping effect touches only the small error part `B r` (Lohner 1987; the "doubleton" of
CAPD, Kapela et al. 2021).  The matrices are exact float matrices; their products with the interval vectors are
outward rounded (`rigorous.py`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certroa.certificates.flow import rigorous as rg
from certroa.systems.interval import Interval


@dataclass
class LohnerSet:
    xhat: np.ndarray
    C: np.ndarray
    r0_lo: np.ndarray
    r0_hi: np.ndarray
    B: np.ndarray
    r_lo: np.ndarray
    r_hi: np.ndarray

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

    def image(self, R: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """`(c, r)` enclosing `R (C r0 + B r)` over the set (R `(n, n)` or `(m, n, n)` float; None: identity)."""
        C, B = self.C, self.B
        if R is not None:
            Rb = np.broadcast_to(R, C.shape)
            C, Cr = rg.matmul(Rb, None, C, None)
            B, Br = rg.matmul(Rb, None, B, None)
        else:
            Cr = Br = None
        a = rg.matvec(C, Cr, *self.r0_midrad())
        b = rg.matvec(B, Br, *self.r_midrad())
        return rg.add(*a, *b)

    def hull(self) -> Interval:
        """Outward-rounded box hull `(m, n)` of the set."""
        return Interval(self.xhat) + rg.to_interval(*self.image())

    def take(self, idx) -> "LohnerSet":
        return LohnerSet(self.xhat[idx], self.C[idx], self.r0_lo[idx], self.r0_hi[idx], self.B[idx],
                         self.r_lo[idx], self.r_hi[idx])

    def put(self, idx, o: "LohnerSet") -> None:
        self.xhat[idx], self.C[idx], self.r0_lo[idx], self.r0_hi[idx] = o.xhat, o.C, o.r0_lo, o.r0_hi
        self.B[idx], self.r_lo[idx], self.r_hi[idx] = o.B, o.r_lo, o.r_hi
