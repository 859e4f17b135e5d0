"""One validated Taylor step of a Lohner set (Lohner 1987; Nedialkov, Jackson & Corliss 1999, Section 4).

Given the set `X_k = {xhat + A r}` with box hull `[X_k]` and a step h (per box):

1. **A-priori enclosure** (`apriori`): a box Y with `[X_k] + [0, h] f(Y) inside Y`.  By the Picard-Lindelof
   argument every solution from `[X_k]` exists on `[t_k, t_k + h]` and stays in `[X_k] + [0, h] f(Y)`, which is
   returned as Y (it excludes finite-time escape; f need only be continuous).
2. **Taylor step with remainder**: with `T(x) = sum_{j<p} h^j f^[j](x)` and the mean-value theorem on `[X_k]`,

       x(t_k + h) in T(xhat) + h^p f^[p](Y) + [S] (x - xhat),   [S] = I + sum_{1<=j<p} h^j D f^[j]([X_k]),

   for every `x = xhat + A r` of the set, i.e. `x(t_k + h) in v + [S] A r` with `v = T(xhat) + h^p f^[p](Y)`.
3. **Doubleton update with QR re-orthogonalisation** (set `xhat + C r0 + B r`, `lohner.py`, so `A r` above is
   `C r0 + B r`): `xhat' = mid(v)`, `C' = mid([S] C)` (a float matrix; `([S] C - C') r0` is an error term),
   `B' = Q` from the QR factorisation of `mid([S] B)` (columns sorted by edge length first, Lohner's pivoting) and

       r' = ([Q^-1] [S] B) r + [Q^-1] ((v - xhat') + ([S] C - C') r0),

   with `[Q^-1]` an enclosure of the exact inverse of the float Q (`rigorous.orthogonal_inverse`).  Then
   `x(t_k + h) in xhat' + C' r0 + B' r'` for every initial state of the set.

Every floating-point operation is outward rounded (`Interval`, `rigorous`).  The remainder term is its own method
(`remainder`) so that a test can replace it (mutation tests); production code never switches it off.
"""

from __future__ import annotations

import numpy as np

from certroa.certificates.flow import rigorous as rg
from certroa.certificates.flow.lohner import LohnerSet
from certroa.certificates.flow.taylor import TaylorTapes
from certroa.systems.interval import Interval, round_down, round_up

_down, _up = round_down, round_up  # short names for the formulas below


class TaylorStep:
    """The validated step above for order `tapes.order`.

    Args:
        tapes: `TaylorTapes` of the system.
        apriori_iters: Picard iterations tried for the a-priori box.
        apriori_inflate: relative inflation of each guess (and `1e-12` absolute).
    """

    def __init__(self, tapes: TaylorTapes, apriori_iters: int = 3, apriori_inflate: float = 0.1):
        self.tapes, self.order = tapes, tapes.order
        self.iters, self.inflate = int(apriori_iters), float(apriori_inflate)

    # -- 1. a-priori enclosure --------------------------------------------------------------------
    def apriori(self, X: Interval, h: np.ndarray) -> tuple[Interval, np.ndarray]:
        """`(Y, ok)`: Y `(m, n)` with `X + [0, h] f(Y)` inside the guess, for the boxes where `ok` `(m,)`."""
        hh = h[:, None]
        first = self._euler(X, hh, self.tapes.f(X))
        ylo, yhi = first.lo.copy(), first.hi.copy()
        ok = np.zeros(X.lo.shape[0], bool)
        todo = np.arange(X.lo.shape[0])
        for _ in range(self.iters):
            guess = self._widen(Interval(ylo[todo], yhi[todo]))
            new = self._euler(Interval(X.lo[todo], X.hi[todo]), hh[todo], self.tapes.f(guess))
            inside = np.all((new.lo >= guess.lo) & (new.hi <= guess.hi), axis=1)
            ylo[todo], yhi[todo] = new.lo, new.hi
            ok[todo[inside]] = True
            todo = todo[~inside]
            if todo.size == 0:
                break
        out = Interval(ylo, yhi)
        return out, ok

    @staticmethod
    def _euler(X: Interval, hh: np.ndarray, F: Interval) -> Interval:
        """`X + [0, h] F` (outward rounded)."""
        lo = np.minimum(0.0, _down(hh * F.lo))
        hi = np.maximum(0.0, _up(hh * F.hi))
        return X + Interval(lo, hi)

    def _widen(self, Y: Interval) -> Interval:
        rad = 0.5 * (Y.hi - Y.lo) * self.inflate + 1e-12 * (1.0 + np.maximum(np.abs(Y.lo), np.abs(Y.hi)))
        return Interval(_down(Y.lo - rad), _up(Y.hi + rad))

    # -- 2. Taylor step -----------------------------------------------------------------------------
    def remainder(self, Y: Interval, h: np.ndarray) -> Interval:
        """`h^p f^[p](Y)` `(m, n)`: the Lagrange remainder of the Taylor series over the step."""
        return self.tapes.remainder(Y, h)

    def point_part(self, xhat: np.ndarray, h: np.ndarray) -> Interval:
        """`T(xhat) = xhat + sum_{1<=j<p} h^j f^[j](xhat)` `(m, n)`."""
        return self.tapes.point(xhat, h) if self.order >= 2 else Interval(xhat)

    def linear_part(self, X: Interval, h: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Midpoint-radius `[S] = I + sum_{1<=j<p} h^j D f^[j](X)` `(m, n, n)` (radius None: exactly I)."""
        m, n = X.lo.shape
        if self.order < 2:
            return np.broadcast_to(np.eye(n), (m, n, n)).copy(), None
        return rg.midrad(self.tapes.jacobian(X, h))

    # -- 3. QR re-orthogonalisation ------------------------------------------------------------------
    @staticmethod
    def _basis(SBc: np.ndarray, S: LohnerSet):
        """`(Q, [Q^-1] mid, rad, perm)`: the new basis from the QR factorisation of `SBc` `(m, n, n)` with its
        columns sorted by the edge lengths of the error parallelepiped (Lohner's pivoting), and the enclosed
        inverse of Q (`rigorous.orthogonal_inverse`)."""
        n = SBc.shape[-1]
        width = np.linalg.norm(SBc, axis=1) * (S.r_hi - S.r_lo)     # edge lengths of the error parallelepiped
        perm = np.argsort(-width, axis=1, kind="stable")
        Q, _ = np.linalg.qr(np.take_along_axis(SBc, perm[:, None, :], axis=2))
        Mc, Mr, ok = rg.orthogonal_inverse(Q)
        if not ok.all():  # Q far from orthogonal (never seen): fall back to B' = I, whose inverse is exact
            bad = ~ok
            Q[bad], Mc[bad], Mr[bad] = np.eye(n), np.eye(n), 0.0
        return Q, Mc, Mr, perm

    def advance(self, S: LohnerSet, X: Interval, Y: Interval, h: np.ndarray) -> tuple[LohnerSet, np.ndarray]:
        """`(set at t + h, (m,) largest radius of the remainder term)` for the boxes of S with hull X and
        a-priori box Y over the step."""
        m, n = S.xhat.shape
        z = self.remainder(Y, h)
        v = self.point_part(S.xhat, h) + z
        xnew = 0.5 * (v.lo + v.hi)
        Sc, Sr = self.linear_part(X, h)
        Cn, SCr = rg.matmul(Sc, Sr, S.C, None)                      # C' = mid([S] C)
        err0 = rg.matvec(np.zeros_like(Cn), SCr, *S.r0_midrad())    # ([S] C - C') r0
        e = rg.add(*rg.midrad(v - Interval(xnew)), *err0)
        SBc, SBr = rg.matmul(Sc, Sr, S.B, None)                     # [S] B
        Q, Mc, Mr, perm = self._basis(SBc, S)
        SBc = np.take_along_axis(SBc, perm[:, None, :], axis=2)
        SBr = np.take_along_axis(SBr, perm[:, None, :], axis=2)
        rc, rr = (np.take_along_axis(a, perm, axis=1) for a in S.r_midrad())
        Tc, Tr = rg.matmul(Mc, Mr, SBc, SBr)                         # [B'^-1] [S] B
        a = rg.matvec(Tc, Tr, rc, rr)
        b = rg.matvec(Mc, Mr, *e)
        c, r = rg.add(*a, *b)
        new = LohnerSet(xnew, Cn, S.r0_lo, S.r0_hi, Q, _down(c - r), _up(c + r))
        zr = 0.5 * (z.hi - z.lo)
        return new, np.max(zr, axis=1)
