"""Quadratic Lyapunov candidate `V(x) = x^T P x` with rigorous cell bounds and a direct Lie-derivative bound.

Over a box with centre z and half-widths h (`x = z + d`, `|d_i| <= h_i`):

    V(x) = z^T P z + 2 (P z) . d + d^T P d,
    v_hi = z^T P z + 2 |P z| . h + h^T |P| h,
    v_lo = max( z^T P z - 2 |P z| . h,  lambda_min(P) dist(0, box)^2 ),     (d^T P d >= 0)
    (round-off of the float sums: a relative 1e-12 of `|z|^T |P| |z|`, which also covers cancellation in z^T P z)
    ||grad V|| = ||2 P x|| <= 2 min( ||P z|| + ||P||_2 ||h||,  || |P z| + |P| h || ),   ||Hess V|| = 2 ||P||_2.

`lie_upper` splits `g(x) = 2 x^T P f(x) = -x^T Q x + 2 (P x) . r(x)`, `Q = -(A^T P + P A)`, `r = f - A x` (an
identity for any matrix A; here the float Jacobian `System.A`): the quadratic part is bounded per box for any
symmetric Q (`_quad_lower`; Q is indefinite for a user P with `A^T P + P A` not negative definite), r by the
interval mean value `r(z) + [Df - A](x - z)` or the Taylor bound around 0,
`||r(x)|| <= ||f(0)|| + ||Df(0) - A|| ||x|| + B2 ||x||^2 / 2` (f(0) and Df(0) - A enclosed by intervals: neither is
exactly 0 in float, and no equilibrium is assumed); min-combined with the natural interval extension of the CasADi
graph of g.  None of these bounds uses f(0) = 0.
A third bound (`second_order=True`) is the Taylor form with Lagrange remainder of the CasADi graph of g:
`sup g <= g_hi(z) + |grad g(z)| . h + h^T |Hess g|_box h / 2` (interval replay of g, grad g, Hess g); its
error is O(h^2) instead of O(h), which cuts the Case III cell count about 5x.

`v_lo` is also bounded through the eigen factor `P = R^T R`: `V >= sum_k dist(0, (R x)_k range)^2`, tight
for thin ellipsoids; `contract` uses the same rows as slabs `|R_k x| <= b_k` to shrink a cell to a box around
`cell ∩ {V <= c}` (interval propagation, one slab and one axis at a time).
Round-off: eigenvalues and norms of P get a relative slack of `1e-9` plus `8 n eps ||P||` (LAPACK's backward error,
which dominates for an ill-conditioned P), float sums `1e-12`.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from certroa.certificates.candidate import Candidate, CellBounds
from certroa.digest import array_digest
from certroa.errors import ConfigError
from certroa.systems.symbolic import SYMBOLIC_LOCK
from certroa.systems.tape import Tape

_EIG = 1e-9
_SUM = 1e-12


class QuadraticCandidate(Candidate):
    """`V(x) = x^T P x` for a symmetric positive-definite `P` `(n, n)`; `second_order` adds the Taylor-form
    Lie bound (module docstring)."""

    def __init__(self, P, second_order: bool = True):
        P = np.asarray(P, dtype=np.float64)
        if P.ndim != 2 or P.shape[0] != P.shape[1]:
            raise ConfigError(f"P must be a square matrix, got shape {P.shape}")
        self.P = 0.5 * (P + P.T)
        eig = np.linalg.eigvalsh(self.P)
        if eig[0] <= 0:
            raise ConfigError(f"P must be positive definite (smallest eigenvalue {eig[0]:.3g})")
        self.n = P.shape[0]
        self.second_order = bool(second_order)
        eig_err = 8 * self.n * np.finfo(float).eps * eig[-1]
        self.lam_min = eig[0] * (1 - _EIG) - eig_err  # may be <= 0 for a very ill-conditioned P: then unused
        self.lam_max = eig[-1] * (1 + _EIG) + eig_err
        self.absP = np.abs(self.P)
        # eigen factor P ~ R^T R (rows: principal axes scaled by sqrt(lambda)) for the tight v_lo and `contract`;
        # |x^T P x - |R x|^2| <= r_err |x|^2 covers the factorisation's round-off
        lam, U = np.linalg.eigh(self.P)
        self.R = np.sqrt(np.maximum(lam, 0.0))[:, None] * U.T
        self.absR = np.abs(self.R)
        self.r_err = (np.linalg.norm(self.P - self.R.T @ self.R, "fro")
                      + 8 * (self.n + 2) * np.finfo(float).eps * np.sum(np.abs(lam))) * (1 + 1e-9)
        self._tapes: dict = {}
        self._systems: dict[int, object] = {}

    def __getstate__(self) -> dict:
        # the tapes hold SX graphs (unpicklable) keyed by id(system): a worker builds its own
        return {**self.__dict__, "_tapes": {}, "_systems": {}}

    def _cached(self, key, system, build):
        """`self._tapes[key]`, built once by `build()`.  The keys hold `id(system)`, so the system is kept alive
        beside its entries: a system freed while its tapes are cached would let a new system reuse its id and be
        handed another field's tapes (unsound bounds for the wrong f).  `build` runs under `SYMBOLIC_LOCK` (it
        may build CasADi graphs) and so must not touch a cached property of the system (`certroa.systems.symbolic`:
        the caller takes those first)."""
        if key not in self._tapes:
            with SYMBOLIC_LOCK:
                if key not in self._tapes:
                    self._tapes[key] = build()
                    self._systems[id(system)] = system
        return self._tapes[key]

    def identity(self) -> dict:
        """`{"type": "quadratic", "digest": array_digest(P), "P": P}` (P itself: small, and `recheck` needs it)."""
        return {"type": "quadratic", "digest": array_digest(self.P), "P": self.P.tolist()}

    def value(self, X):
        X = np.asarray(X, dtype=np.float64)
        return np.einsum("mi,ij,mj->m", X, self.P, X)

    def grad(self, X):
        return 2.0 * np.asarray(X, dtype=np.float64) @ self.P

    def cell_bounds(self, lo, hi) -> CellBounds:
        z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        Pz = z @ self.P
        vz = np.einsum("mi,mi->m", z, Pz)
        vabs = np.einsum("mi,ij,mj->m", np.abs(z), self.absP, np.abs(z))  # scale of the round-off of vz
        lin = 2.0 * np.sum(np.abs(Pz) * h, 1)
        quad = np.einsum("mi,ij,mj->m", h, self.absP, h)
        dist = np.linalg.norm(np.clip(0.0, lo, hi), axis=1)
        v_lo = np.maximum(vz - lin - _SUM * (vabs + lin) - 1e-300, max(self.lam_min, 0.0) * dist**2 * (1 - _SUM))
        v_lo = np.maximum(np.maximum(v_lo, 0.0), self._factor_lower(lo, hi))
        v_hi = (vz + lin + quad) * (1 + _SUM) + _SUM * vabs + 1e-300
        g1 = np.linalg.norm(Pz, axis=1) + self.lam_max * np.linalg.norm(h, axis=1)
        g2 = np.linalg.norm(np.abs(Pz) + h @ self.absP, axis=1)
        grad_sup = 2.0 * np.minimum(g1, g2) * (1 + _SUM)
        hess_sup = np.full(lo.shape[0], 2.0 * self.lam_max)
        return CellBounds(v_lo, v_hi, grad_sup, hess_sup)

    # -- whitened interval hull: |R x|^2 with (R x)_k in [w_k - s_k, w_k + s_k] -------------------------
    def _rows(self, lo, hi):
        """Per-cell enclosure `[a, b]` `(m, n)` of `R x` over the box, and the bound of `|x|^2` there."""
        z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        w, sp = z @ self.R.T, h @ self.absR.T
        sp = sp * (1 + _SUM) + _SUM * (np.abs(z) @ self.absR.T) + 1e-300  # round-off of both products
        x2 = np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2, 1)
        return w - sp, w + sp, x2

    def _factor_lower(self, lo, hi):
        """`min V` over each box >= `sum_k dist(0, [a_k, b_k])^2 - r_err |x|^2_max` (exact for boxes aligned
        with the principal axes; much tighter than the centred form for thin ellipsoids)."""
        a, b, x2 = self._rows(lo, hi)
        dist = np.maximum(np.maximum(a, -b), 0.0)
        return np.sum(dist * dist, 1) * (1 - _SUM) - self.r_err * x2

    def contract(self, lo, hi, c, passes: int = 2):
        """Boxes containing `[lo, hi] ∩ {x^T P x <= c}` (see `Candidate.contract`).

        Each principal row gives `|R_k x| <= b_k = sqrt(c' - sum_{l != k} dist_l^2)`, `c' = c + r_err |x|^2_max`;
        each such slab is propagated to every axis i by interval arithmetic:
        `R_ki x_i in [-b_k, b_k] - sum_{j != i} R_kj [lo_j, hi_j]`.  All new bounds are widened by a relative 1e-12.
        """
        lo, hi = np.array(lo, dtype=np.float64), np.array(hi, dtype=np.float64)
        Rm, tiny = self.R, 1e-12 * np.max(self.absR)
        gone = np.zeros(lo.shape[0], bool)
        for _ in range(passes):
            a, b, x2 = self._rows(lo, hi)
            dist2 = np.maximum(np.maximum(a, -b), 0.0) ** 2
            cp = (c + self.r_err * x2) * (1 + _SUM)
            room = cp[:, None] - (np.sum(dist2, 1)[:, None] - dist2) * (1 - 4 * _SUM)
            empty = np.any(room < 0, axis=1)
            bk = np.sqrt(np.maximum(room, 0.0)) * (1 + _SUM)
            for k in range(self.n):
                r = Rm[k]
                t_lo, t_hi = np.minimum(r * lo, r * hi), np.maximum(r * lo, r * hi)  # (m, n) terms R_kj x_j
                s_lo, s_hi = t_lo.sum(1, keepdims=True), t_hi.sum(1, keepdims=True)
                rest_lo, rest_hi = s_lo - t_lo, s_hi - t_hi  # sum over j != i
                scale = np.abs(t_lo).sum(1, keepdims=True) + np.abs(t_hi).sum(1, keepdims=True)
                u_hi = bk[:, k:k + 1] - rest_lo + 4 * _SUM * scale + 1e-300  # upper bound of R_ki x_i
                u_lo = -bk[:, k:k + 1] - rest_hi - 4 * _SUM * scale - 1e-300
                for i in np.flatnonzero(np.abs(r) > tiny):
                    q1, q2 = u_lo[:, i] / r[i], u_hi[:, i] / r[i]
                    nlo, nhi = np.minimum(q1, q2), np.maximum(q1, q2)
                    nlo = nlo - _SUM * np.abs(nlo) - 1e-300
                    nhi = nhi + _SUM * np.abs(nhi) + 1e-300
                    lo[:, i] = np.maximum(lo[:, i], nlo)
                    hi[:, i] = np.minimum(hi[:, i], nhi)
            gone |= empty | np.any(lo > hi, axis=1)
            hi[gone] = lo[gone]  # keep the arithmetic of later passes finite; marked empty below
        hi[gone] = lo[gone] - 1.0
        return lo, hi

    def sublevel_box(self, c):
        """`|x_i| <= sqrt(c (P^-1)_ii)` is the exact bounding box of the ellipsoid.  The float inverse M of P is
        off by `||P^-1 - M||_2 <= ||M|| d / (1 - d)`, `d >= ||I - M P||_2` (residual plus its own round-off,
        about cond(P) eps), and `(P^-1)_ii <= M_ii + ||P^-1 - M||_2`; when P is too ill-conditioned for that
        (d >= 1/2) the box `|x_i| <= sqrt(c / lambda_min(P))` is used (None if lambda_min is not safely > 0)."""
        c = float(c)
        if not c >= 0:  # NaN or negative: no set to bound
            return None if c != c else (np.zeros(self.n), np.zeros(self.n))
        n, eps = self.n, np.finfo(float).eps
        M = np.linalg.inv(self.P)
        resid = np.eye(n) - M @ self.P
        d = (np.linalg.norm(resid, 2) + (n + 2) * eps * np.linalg.norm(np.abs(M) @ self.absP, 2) + n * eps) * (1 + 1e-9)
        if np.all(np.isfinite(M)) and d < 0.5:
            err = np.linalg.norm(M, 2) * (1 + 1e-9) * d / (1 - d)
            diag = np.diag(M) + err
        elif self.lam_min > 0:
            diag = np.full(n, 1.0 / self.lam_min)
        else:
            return None
        half = np.sqrt(c * diag) * (1 + _EIG)
        return -half, half

    # -- direct bound of the Lie derivative ---------------------------------------------------
    def _lie_tape(self, system):
        x = system.x_sym
        return self._cached(id(system), system, lambda: Tape(x, 2.0 * ca.mtimes([x.T, ca.DM(self.P), system.f_expr])))

    def lie_upper(self, system, lo, hi, level=None, exclude=None):
        """`(m,)` rigorous upper bounds of `sup 2 x^T P f(x)` over each box (module docstring)."""
        out = np.full(lo.shape[0], np.inf)
        rest = np.arange(lo.shape[0])
        smooth = system.twice_differentiable  # no second-derivative bounds for a field with kinks (fabs)
        if self.second_order and smooth:  # usually the tightest: the other bounds only where it does not prove
            out = self._second_order_upper(system, lo, hi, level)
            rest = np.flatnonzero(~(out < 0))
        if rest.size:
            L, H = lo[rest], hi[rest]
            _, natural = self._lie_tape(system).interval(L, H)
            other = np.minimum(natural.reshape(-1), self._remainder_upper(system, L, H))
            if smooth:
                other = np.minimum(other, self._taylor_upper(system, L, H))
            out[rest] = np.minimum(out[rest], other)
        return out

    def _second_order_tapes(self, system):
        def build():
            x = system.x_sym
            g = 2.0 * ca.mtimes([x.T, ca.DM(self.P), system.f_expr])
            return Tape(x, ca.vertcat(g, ca.gradient(g, x))), Tape(x, ca.hessian(g, x)[0])

        return self._cached(("second", id(system)), system, build)

    def _second_order_upper(self, system, lo, hi, level=None):
        """Taylor form with Lagrange remainder, `g(z + d) = g(z) + grad g(z) . d + d^T Hess g(xi) d / 2`:
        `sup g <= g_hi(z) + |grad g(z)| . h + rem / 2` (all enclosures by interval replay), where
        `rem = sum_i max(H_ii, 0) h_i^2 + sum_{i != j} |H_ij| h_i h_j` bounds `d^T H d` for every H in the box
        enclosure of Hess g (a negative diagonal can only lower `d^T H d`, since `d_i^2 >= 0`).

        With `level` c the bound is of `h = g + l (c - V)`, `l >= 0` (`h >= g` on `{V <= c}`, so it bounds g on
        the part of the box inside the sublevel set): `grad h = grad g - 2 l P x`, `Hess h = Hess g - 2 l P`,
        l by least squares of `|h (grad g(z) - 2 l P z)|` (any l >= 0 is sound); the smaller bound is kept."""
        t1, t2 = self._second_order_tapes(system)
        z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        m, n = z.shape
        a, b = t1.interval(z, z)
        a, b = a.reshape(m, -1), b.reshape(m, -1)
        Hl, Hh = t2.interval(lo, hi)
        Hl, Hh = Hl.reshape(m, n, n), Hh.reshape(m, n, n)
        off = ~np.eye(n, dtype=bool)

        def bound(g_hi, glo, ghi, Hlo, Hhi):
            lin = np.sum(np.maximum(np.abs(glo), np.abs(ghi)) * h, 1)
            Hm = np.where(off, np.maximum(np.abs(Hlo), np.abs(Hhi)), np.maximum(Hhi, 0.0))
            quad = 0.5 * np.einsum("mi,mij,mj->m", h, Hm, h)
            return g_hi + (lin + quad) * (1 + _SUM) + _SUM * np.abs(g_hi) + 1e-300

        out = bound(b[:, 0], a[:, 1:], b[:, 1:], Hl, Hh)
        if level is None:
            return out
        gv = 2.0 * z @ self.P                                       # grad V(z)
        gm = 0.5 * (a[:, 1:] + b[:, 1:])
        h2 = h * h
        lam = np.maximum(0.0, np.sum(h2 * gm * gv, 1) / (np.sum(h2 * gv * gv, 1) + 1e-300))
        vz = np.einsum("mi,mi->m", z, z @ self.P)
        err = _SUM * (np.abs(vz) + abs(float(level)) + np.sum(np.abs(gv) * h, 1)) * lam  # round-off of the l terms
        shift = (lam[:, None] * gv)
        slack = _SUM * np.abs(shift) + 1e-300
        P2 = 2.0 * lam[:, None, None] * self.P[None]
        Pslack = _SUM * np.abs(P2) + 1e-300
        mult = bound(b[:, 0] + lam * (float(level) - vz) + err, a[:, 1:] - shift - slack, b[:, 1:] - shift + slack,
                     Hl - P2 - Pslack, Hh - P2 + Pslack)
        return np.minimum(out, mult)

    def _remainder_upper(self, system, lo, hi):
        """`g = -x^T Q x + 2 (P x) . r(x)` with `r(x) in r(z) + [Df - A]_box (x - z)` (interval mean value)."""
        A = system.A
        Q, lam, q_err = self._q_matrix(system)
        z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        q_lo = self._quad_lower(Q, lam, lo, hi) - q_err * np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2, 1)
        flo, fhi = system.f_interval(z, z)
        Az = z @ A.T
        slack = 1e-13 * (np.abs(z) @ np.abs(A).T) + 1e-300
        jlo, jhi = system.jacobian_interval(lo, hi)
        M = np.maximum(np.abs(jlo - A), np.abs(jhi - A))
        spread = np.einsum("mij,mj->mi", M, h) * (1 + _SUM)
        r_lo, r_hi = flo - Az - slack - spread, fhi - Az + slack + spread
        Pz = z @ self.P
        ph = h @ self.absP * (1 + _SUM)
        p_lo, p_hi = Pz - ph, Pz + ph
        prod = np.maximum(np.maximum(p_lo * r_lo, p_lo * r_hi), np.maximum(p_hi * r_lo, p_hi * r_hi))
        return (-q_lo + 2.0 * np.sum(prod, 1)) * (1 + _SUM) + 1e-300

    @staticmethod
    def _quad_lower(Q, lam, lo, hi):
        """Lower bound of `x^T Q x` over each box, for any symmetric Q with `lambda_min(Q) >= lam`.

        With `x = z + d`, `|d_i| <= h_i`: `x^T Q x = z^T Q z + 2 (Q z) . d + d^T Q d`, and

            d^T Q d >= max( min(lam, 0) ||h||^2,  sum_i min(Q_ii, 0) h_i^2 - sum_{i != j} |Q_ij| h_i h_j ),

        (both 0 when Q >= 0, so the bound is `z^T Q z - 2 |Q z| . h` then); the eigenvalue bound gives
        `x^T Q x >= lam dist(0, box)^2` for `lam >= 0` and `>= lam max_{x in box} ||x||^2` for `lam < 0`.
        Round-off: a relative 1e-12 of `|z|^T |Q| |z|`, `|Q z| . h` and of the d-terms."""
        z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        aQ = np.abs(Q)
        Qz = z @ Q
        qz = np.einsum("mi,mi->m", z, Qz)
        qabs = np.einsum("mi,ij,mj->m", np.abs(z), aQ, np.abs(z))
        lin = 2.0 * np.sum(np.abs(Qz) * h, 1)
        diag = np.diag(Q)
        off = aQ - np.diag(np.diag(aQ))
        dd_elem = np.sum(np.minimum(diag, 0.0) * h * h, 1) - np.einsum("mi,ij,mj->m", h, off, h)
        dd_eig = min(float(lam), 0.0) * np.sum(h * h, 1)
        dd = np.maximum(dd_elem, dd_eig)
        dd_abs = np.einsum("mi,ij,mj->m", h, aQ, h) + abs(min(float(lam), 0.0)) * np.sum(h * h, 1)
        centred = qz - lin + dd - _SUM * (qabs + lin + dd_abs) - 1e-300
        if lam >= 0:
            eig = lam * np.sum(np.clip(0.0, lo, hi) ** 2, 1) * (1 - _SUM)
        else:
            eig = lam * np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2, 1) * (1 + _SUM)
        return np.maximum(centred, eig)

    def _q_matrix(self, system):
        """`Q = -(A^T P + P A)` and a rigorous lower bound of its smallest eigenvalue (may be <= 0)."""
        A = system.A  # a cached property: before `_cached` takes the lock

        def build():
            Q = -(A.T @ self.P + self.P @ A)
            Q = 0.5 * (Q + Q.T)
            lam = np.linalg.eigvalsh(Q)[0]
            # eigenvalue error of the computed Q (and of Q itself from round-off of A, P): Weyl + slack
            lam -= _EIG * np.linalg.norm(Q, 2) + 4 * self.n * np.finfo(float).eps * (
                np.linalg.norm(A, 2) * self.lam_max)
            # |x^T (Q_exact - Q_float) x| <= q_err ||x||^2: round-off of the products A^T P, P A (n-term sums,
            # gamma_n), their sum and the symmetrisation, elementwise <= (n + 2) u (|A|^T |P| + |P| |A|)
            aA = np.abs(A)
            q_err = 2 * (self.n + 2) * np.finfo(float).eps * np.linalg.norm(aA.T @ self.absP + self.absP @ aA, 2)
            q_err *= 1 + 1e-9
            return Q, lam, q_err

        return self._cached(("Q", id(system)), system, build)

    def _taylor_upper(self, system, lo, hi):
        """`g(x) = -x^T Q x + 2 (P x) . r(x)`, `r = f - A x`, with the Taylor expansion of r around 0

            ||r(x)|| <= e0 + e1 ||x|| + (B2 / 2) ||x||^2,   e0 >= ||f(0)||,  e1 >= ||Df(0) - A||,

        (f(0) and Df(0) enclosed by intervals: neither f(0) = 0 nor A = Df(0) holds exactly in float), B2 the
        rigorous sup of ||D2f|| over the box hull of all cells and the SEP (it contains every segment [0, x])."""
        from certroa.systems.bounds import f_norm, hess_norm, offset_norm

        Q, lam, q_err = self._q_matrix(system)
        z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        q_lo = self._quad_lower(Q, lam, lo, hi) - q_err * np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2, 1)
        hull_lo, hull_hi = np.minimum(lo.min(0), 0.0), np.maximum(hi.max(0), 0.0)
        b2 = float(hess_norm(system, hull_lo[None], hull_hi[None])[0])
        Pz = z @ self.P
        px_sup = np.minimum(np.linalg.norm(Pz, axis=1) + self.lam_max * np.linalg.norm(h, axis=1),
                            np.linalg.norm(np.abs(Pz) + h @ self.absP, axis=1))
        x_sup2 = np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2, 1)
        zero = np.zeros((1, self.n))
        e0, e1 = float(f_norm(system, zero, zero)[0]), float(offset_norm(system, system.A, zero, zero)[0])
        r_sup = 2.0 * e0 + 2.0 * e1 * np.sqrt(x_sup2) * (1 + _SUM) + b2 * x_sup2
        return (-q_lo + px_sup * r_sup) * (1 + _SUM) + 1e-300
