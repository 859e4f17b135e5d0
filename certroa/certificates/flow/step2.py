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
`|H_c|[|q + B r|, |q + B r|]/2` and `H_r[|delta|, |delta|]/2` (|delta| bounded by the hull around xhat; with
`hessian_pieces = k > 1` the Hessian is also enclosed on the sub-hulls `xhat + (j/k)(X - xhat)`, where the
remainder's weight `1 - s` is largest, `hessian_radius_term`): all third order in w or linear in the small error part.

**Ball part.**  Near an equilibrium whose modes share one decay rate (every paper case: `D_i = 0.1 M_i`) the QR
frame of the box part never becomes triangular, so the box keeps wrapping (measured: Case III boxes 0.01 from
the SEP blow up after 45 s).  The set therefore carries a second error part, the ball `{W^-1 y : |y|_2 <= rho}`
of the Lyapunov norm `|W x|_2` (`lyapunov_metric`, in which the linearised flow contracts); it is mapped by a
rigorous bound `g >= |W [J] W^-1|_2` (`rigorous.spectral_norm_up`), and per box and step the new error goes to
whichever part grows less (`_ball`).  Everything is outward rounded (`rigorous.py`).
"""

from __future__ import annotations

import numpy as np

from certroa.certificates.flow import rigorous as rg
from certroa.certificates.flow.lohner import LohnerSet
from certroa.certificates.flow.step import TaylorStep
from certroa.systems.interval import Interval, round_down, round_up

_down, _up = round_down, round_up  # short names for the formulas below
PIECES = (1, 2, 4, 8)  # allowed `hessian_pieces` (powers of two: the fractions j / k of `sub_hulls` are exact)


def make_step(system, settings) -> TaylorStep:
    """The validated step of `settings` (`FlowSettings`: order, degree, backend, a-priori parameters); the
    second-order step gets the ball norm `lyapunov_metric(system)` and `hessian_pieces`."""
    from certroa.certificates.flow.taylor import TaylorTapes

    tapes = TaylorTapes(system, settings.order, settings.backend, second=settings.degree == 2)
    if settings.degree == 2:
        return SecondOrderStep(tapes, settings.apriori_iters, settings.apriori_inflate, lyapunov_metric(system),
                               settings.hessian_pieces)
    return TaylorStep(tapes, settings.apriori_iters, settings.apriori_inflate)


def lyapunov_metric(system) -> np.ndarray:
    """`W` `(n, n)` with `W^T W = P`, `A^T P + P A = -I` (A the linearisation at the SEP): the linearised flow
    contracts in `|W x|_2`.  None when A is not Hurwitz (no ball part then)."""
    from scipy.linalg import solve_continuous_lyapunov

    A = np.asarray(system.A, float)
    if not np.all(np.linalg.eigvals(A).real < 0):
        return None
    P = solve_continuous_lyapunov(A.T, -np.eye(A.shape[0]))
    W = np.linalg.cholesky(0.5 * (P + P.T)).T
    return W / np.linalg.norm(W, 2)


def hessian_radius_term(Hc, Hr, Hsub, dlt) -> np.ndarray:
    """`(m, n)` bound of `|(H - H_c)[delta, delta]| / 2` in the Lagrange remainder: with
    `T(xhat + delta) = T(xhat) + J delta + int_0^1 (1 - s) H(xhat + s delta)[delta, delta] ds` and
    `H(xhat + s delta)` in `[H](X_j)` for `s <= j / k` (`Hsub`, the enclosures over `sub_hulls`; `X_k = X`),

        |int_0^1 (1 - s) (H - H_c)[delta, delta] ds| <= sum_j w_j D_j[|delta|, |delta|],
        w_j = int_{(j-1)/k}^{j/k} (1 - s) ds = (2k - 2j + 1) / (2 k^2),   D_j = max|[H](X_j) - H_c|,  D_k = H_r.

    Why: the whole hull's radius `H_r` is the largest error of Case III's second-order step (session 9);
    near `xhat` (small s) the Hessian varies less, and the weight `1 - s` is largest there: with k = 2,
    `D_1 ~ H_r / 2` gives about `(3/16 + 1/8) H_r = 0.31 H_r` instead of `H_r / 2`.  The smaller of this and
    the plain `H_r[|delta|, |delta|] / 2` is taken (both are bounds; `[H](X_j)` within `[H](X)` makes this
    one the smaller up to rounding)."""
    plain = 0.5 * rg.form_up(Hr, dlt, dlt)
    k = len(Hsub) + 1
    if k == 1:
        return plain
    out = np.zeros_like(plain)
    for j, Hj in enumerate(Hsub, start=1):
        D = np.maximum(_up(Hj.hi - Hc), _up(Hc - Hj.lo))
        out = _up(out + _up(((2 * k - 2 * j + 1) / (2 * k * k)) * rg.form_up(D, dlt, dlt)))  # w_j exact (k = 2^i)
    out = _up(out + _up((1.0 / (2 * k * k)) * rg.form_up(Hr, dlt, dlt)))
    return np.minimum(out, plain)


class SecondOrderStep(TaylorStep):
    """The step above; `tapes` must be built with `second=True` (order >= 2)."""

    def __init__(self, tapes, apriori_iters: int = 3, apriori_inflate: float = 0.1, metric: np.ndarray | None = None,
                 hessian_pieces: int = 1):
        if not getattr(tapes, "second", False):
            raise ValueError("SecondOrderStep needs TaylorTapes(..., second=True)")
        if hessian_pieces not in PIECES:
            raise ValueError(f"hessian_pieces must be one of {PIECES} (exact fractions j/k), got {hessian_pieces}")
        self.pieces = int(hessian_pieces)
        super().__init__(tapes, apriori_iters, apriori_inflate)
        self.W = None if metric is None else np.asarray(metric, float)
        self.Wi = None if metric is None else np.linalg.inv(self.W)

    def sub_hulls(self, xhat: np.ndarray, X: Interval) -> list[Interval]:
        """`X_j = xhat + (j / k) (X - xhat)`, j = 1..k-1 (k = `pieces`, a power of two: j / k is exact), outward
        rounded: `X_j` holds `xhat + s delta` for every `delta in X - xhat` and `0 <= s <= j / k`."""
        k = self.pieces
        below = np.minimum(_down(X.lo - xhat), 0.0)  # <= 0 <= above even if xhat sat on the hull's edge
        above = np.maximum(_up(X.hi - xhat), 0.0)
        return [Interval(_down(xhat + _down((j / k) * below)), _up(xhat + _up((j / k) * above))) for j in range(1, k)]

    def second_order_terms(self, Hc, Hr, Cb, b, dlt, cross=None, Hsub=()) -> np.ndarray:
        """`(m, n)` bound of the parts of `[H][delta, delta] / 2` not carried in Q': the cross terms
        `H_c[C r0, q + B r]` (both orders, halved; `cross` a tighter bound of them when given, `cross_terms`),
        `H_c[q + B r, q + B r] / 2` and `(H - H_c)[delta, delta] / 2` (`hessian_radius_term` with the
        sub-hull enclosures `Hsub` over `sub_hulls`; its own method so that a test can drop it; production code
        never does)."""
        absH = np.abs(Hc)
        out = rg.form_up(absH, Cb, b)
        bb = rg.form_up(absH, b, b)
        if cross is not None:
            out, bb = np.minimum(out, cross[0]), np.minimum(bb, cross[1])
        out = _up(out + 0.5 * bb)
        return _up(out + hessian_radius_term(Hc, Hr, Hsub, dlt))

    def cross_terms(self, Hc, C, a0, b1, rho) -> tuple[np.ndarray, np.ndarray]:
        """`(cross, quad)` `(m, n)` each: bounds of the cross terms `(H_c[C r0, E] + H_c[E, C r0]) / 2 =
        E^T Hs_i C r0` and of `|H_c[E, E]| = |E^T Hs_i E|` over the set, `Hs_i = (H_c,i + H_c,i^T) / 2`,
        `E = q + B r + W^-1 y` (`|q + B r| <= b1`, `|y|_2 <= rho`, `|r0| <= a0`), with `Hs_i C` and `Hs_i W^-1`
        formed first, so that neither the sum over the state index of `C r0` nor that of the ball is bounded term
        by term (Cauchy-Schwarz for the ball, `|M|_2 <= |M|_F`):

            |(q + B r)^T Hs_i C r0| <= b1^T |Hs_i C| a0,
            |y^T W^-T Hs_i C r0|    <= rho | |W^-T Hs_i C| a0 |_2,
            |E^T Hs_i E|            <= |Hs_i|[b1, b1] + 2 rho | |Hs_i W^-1|^T b1 |_2 + rho^2 |W^-T Hs_i W^-1|_F.

        Why: the plain bound `|H_c|[|C r0|, |q + B r + W^-1 y|]` multiplies the box of the ball (up to cond(W)
        times its radius per axis) into every entry of |H|; along Case III's flows that made the ball's own cross
        term feed its growth (its radius grew about 2.5 % a step, the enclosure blowing up after 30-40 s while
        the linearised image of the box stayed 0.01-0.03 wide, benchmarks/results/flow.md)."""
        m, n = a0.shape
        Hs = 0.5 * (Hc + np.swapaxes(Hc, -1, -2))
        aHs = np.abs(Hs)
        Hsr = aHs * (2.0 * rg.U) + rg.TINY                                # fl(a + b) / 2: one rounding (<= u/(1-u))
        HC, HCr = rg.matmul(Hs, Hsr, C[:, None], None)                    # (m, n, n, n): Hs_i C
        cross = rg.form_up(np.abs(HC) + HCr, b1, a0)
        quad = rg.form_up(aHs + Hsr, b1, b1)
        if self.W is None or rho is None:
            return cross, quad
        Wt = np.broadcast_to(self.Wi.T, (m, 1, n, n))
        G, Gr = rg.matmul(Wt, None, HC, HCr)                              # W^-T Hs_i C
        v = rg.absmatvec_up((np.abs(G) + Gr).reshape(m, n * n, n), a0).reshape(m, n, n)
        cross = _up(cross + _up(rho[:, None] * rg.norm2_up(v)))
        HW, HWr = rg.matmul(Hs, Hsr, np.broadcast_to(self.Wi, (m, 1, n, n)), None)   # Hs_i W^-1
        u = rg.absmatvec_up(np.swapaxes(np.abs(HW) + HWr, -1, -2).reshape(m, n * n, n), b1).reshape(m, n, n)
        WHW, WHWr = rg.matmul(Wt, None, HW, HWr)                          # W^-T Hs_i W^-1
        fro = rg.norm2_up((np.abs(WHW) + WHWr).reshape(m, n, n * n))
        ring = _up(2.0 * _up(rho[:, None] * rg.norm2_up(u)))
        quad = _up(_up(quad + ring) + _up(_up(rho * rho)[:, None] * fro))
        return cross, quad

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
        Br = rg.absmatvec_up(S.B, _up(np.abs(rc) + rr))              # |B r|
        Bb = _up(Br + S.ball_box())                                   # |B r + W^-1 y|
        b = _up(qb + Bb)                                              # |q + B r|
        dlt = _up(np.maximum(X.hi - S.xhat, S.xhat - X.lo))           # |delta| over the hull
        b1 = _up(qb + Br)                                             # |q + B r| without the ball
        cross = self.cross_terms(Hc, S.C, a0, b1, S.rho)
        Hsub = [self.tapes.hessian(Xj, h) for Xj in self.sub_hulls(S.xhat, X)]
        terms = [rg.matvec(np.zeros_like(Cn), CnR, r0c, r0r)[1],       # ([J] C - C') r0
                 0.5 * rg.form_up(Qr, a0, a0),                        # (exact - Q')[r0, r0] / 2
                 rg.absmatvec_up(Jr, qb),                             # J_r |q|
                 self.second_order_terms(Hc, Hr, Cb, b, dlt, cross, Hsub)]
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
        if self.W is not None:
            self._ball(new, S, Jc, Jr, JBc, JBr, rc, rr, e, Tc, Tr)
        zr = 0.5 * (z.hi - z.lo)
        return new, np.max(zr, axis=1)

    def _ball(self, new: LohnerSet, S: LohnerSet, Jc, Jr, JBc, JBr, rc, rr, e, Tc, Tr) -> None:
        """The ball part: `rho' >= g rho`, `g >= |W [J] W^-1|_2` (a rigorous spectral-norm bound).

        Where the ball grows less than the box part would this step (`g < max(1, g_box)`, `g_box` the growth of
        the box part's largest edge under `[B'^-1] [J] B`, wrapping included: near an equilibrium whose modes
        share one decay rate the QR frame keeps wrapping, the ball contracts) the new error e goes into the ball
        instead of the box part, `rho' = g rho + | |W| |e| |_2`, and the box part `[J] B r` joins it too when that
        costs no more than the ball already holds (`| |W| |[J] B r| |_2 <= g rho`: moving a box into a ball loses up to
        `sqrt(n) cond(W)`); elsewhere the ball is only carried and e stays in the box (the QR-Lohner update
        already in `new`)."""
        m, n = new.xhat.shape
        rho = S.rho if S.rho is not None else np.zeros(m)
        W = np.broadcast_to(self.W, (m, n, n))
        JW, JWr = rg.matmul(Jc, Jr, np.broadcast_to(self.Wi, (m, n, n)), None)
        Mg, Mgr = rg.matmul(W, None, JW, JWr)
        g = rg.spectral_norm_up(Mg, Mgr)
        rho_new = _up(g * rho, 2)
        # the box part's growth this step (wrapping included): where the ball grows less, errors go to the ball
        r_abs = _up(np.abs(rc) + rr)
        size = np.max(r_abs, axis=1)
        grown = np.max(rg.absmatvec_up(np.abs(Tc) + Tr, r_abs), axis=1)
        g_box = np.where(size > 0, grown / np.where(size > 0, size, 1.0), 1.0)
        into = np.flatnonzero(g < np.maximum(1.0, g_box))
        if into.size:
            k = into
            carried = _up(g[k] * rho[k], 2)
            new_err = rg.norm2_up(rg.absmatvec_up(W[k], _up(np.abs(e[0][k]) + e[1][k])))
            box = rg.norm2_up(rg.absmatvec_up(W[k], rg.absmatvec_up(np.abs(JBc[k]) + JBr[k],
                                                                       _up(np.abs(rc[k]) + rr[k]))))
            join = box <= carried
            rho_new[k] = _up(carried + new_err + np.where(join, box, 0.0))
            # the box part without e: r' = [B'^-1] [J] B r, recomputed only where e went to the ball
            keep = k[~join]
            if keep.size:
                c, r = rg.matvec(Tc[keep], Tr[keep], rc[keep], rr[keep])
                new.r_lo[keep], new.r_hi[keep] = _down(c - r), _up(c + r)
            gone = k[join]
            new.r_lo[gone], new.r_hi[gone] = 0.0, 0.0
        new.rho, new.Wi = rho_new, self.Wi
