"""Quadratic Lyapunov candidate `V(x) = x^T P x` with rigorous cell bounds and a direct Lie-derivative bound.

Over a box with centre z and half-widths h (`x = z + d`, `|d_i| <= h_i`):

    V(x) = z^T P z + 2 (P z) . d + d^T P d,
    v_hi = z^T P z + 2 |P z| . h + h^T |P| h,
    v_lo = max( z^T P z - 2 |P z| . h,  lambda_min(P) dist(0, box)^2 ),     (d^T P d >= 0)
    ||grad V|| = ||2 P x|| <= 2 min( ||P z|| + ||P||_2 ||h||,  || |P z| + |P| h || ),   ||Hess V|| = 2 ||P||_2.

`lie_upper` splits `g(x) = 2 x^T P f(x) = -x^T Q x + 2 (P x) . r(x)`, `Q = -(A^T P + P A)`, `r = f - A x`:
the quadratic part is bounded exactly-ish per box, r by the interval mean value `r(z) + [Df - A](x - z)` or the
Taylor bound `||r|| <= B2 ||x||^2 / 2`; min-combined with the natural interval extension of the CasADi graph of g.
Round-off: eigenvalues and norms of P get a relative slack of `1e-9`, float sums `1e-12`.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from certroa.certificates.candidate import Candidate, CellBounds
from certroa.errors import ConfigError
from certroa.systems.tape import Tape

_EIG = 1e-9
_SUM = 1e-12


class QuadraticCandidate(Candidate):
    """`V(x) = x^T P x` for a symmetric positive-definite `P` `(n, n)`."""

    def __init__(self, P):
        P = np.asarray(P, dtype=np.float64)
        if P.ndim != 2 or P.shape[0] != P.shape[1]:
            raise ConfigError(f"P must be a square matrix, got shape {P.shape}")
        self.P = 0.5 * (P + P.T)
        eig = np.linalg.eigvalsh(self.P)
        if eig[0] <= 0:
            raise ConfigError(f"P must be positive definite (smallest eigenvalue {eig[0]:.3g})")
        self.n = P.shape[0]
        self.lam_min = eig[0] * (1 - _EIG)
        self.lam_max = eig[-1] * (1 + _EIG)
        self.absP = np.abs(self.P)
        self._tapes: dict[int, tuple] = {}

    def value(self, X):
        X = np.asarray(X, dtype=np.float64)
        return np.einsum("mi,ij,mj->m", X, self.P, X)

    def grad(self, X):
        return 2.0 * np.asarray(X, dtype=np.float64) @ self.P

    def cell_bounds(self, lo, hi) -> CellBounds:
        z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        Pz = z @ self.P
        vz = np.einsum("mi,mi->m", z, Pz)
        lin = 2.0 * np.sum(np.abs(Pz) * h, 1)
        quad = np.einsum("mi,ij,mj->m", h, self.absP, h)
        dist = np.linalg.norm(np.clip(0.0, lo, hi), axis=1)
        v_lo = np.maximum(vz - lin - _SUM * (vz + lin) - 1e-300, self.lam_min * dist**2 * (1 - _SUM))
        v_lo = np.maximum(v_lo, 0.0)
        v_hi = (vz + lin + quad) * (1 + _SUM) + 1e-300
        g1 = np.linalg.norm(Pz, axis=1) + self.lam_max * np.linalg.norm(h, axis=1)
        g2 = np.linalg.norm(np.abs(Pz) + h @ self.absP, axis=1)
        grad_sup = 2.0 * np.minimum(g1, g2) * (1 + _SUM)
        hess_sup = np.full(lo.shape[0], 2.0 * self.lam_max)
        return CellBounds(v_lo, v_hi, grad_sup, hess_sup)

    def sublevel_box(self, c):
        """`|x_i| <= sqrt(c (P^-1)_ii)` is the exact bounding box of the ellipsoid; inflated by 1e-9."""
        half = np.sqrt(max(float(c), 0.0) * np.diag(np.linalg.inv(self.P))) * (1 + _EIG)
        return -half, half

    # -- direct bound of the Lie derivative ---------------------------------------------------
    def _lie_tape(self, system):
        key = id(system)
        if key not in self._tapes:
            x = system.x_sym
            self._tapes[key] = Tape(x, 2.0 * ca.mtimes([x.T, ca.DM(self.P), system.f_expr]))
        return self._tapes[key]

    def lie_upper(self, system, lo, hi):
        """`(m,)` rigorous upper bounds of `sup 2 x^T P f(x)` over each box (module docstring)."""
        tg = self._lie_tape(system)
        _, natural = tg.interval(lo, hi)
        return np.minimum(np.minimum(natural.reshape(-1), self._remainder_upper(system, lo, hi)),
                          self._taylor_upper(system, lo, hi))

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
        """Lower bound of `x^T Q x` over each box: `max(z^T Q z - 2 |Q z| . h, lam dist(0, box)^2)`."""
        z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        Qz = z @ Q
        qz = np.einsum("mi,mi->m", z, Qz)
        lin = 2.0 * np.sum(np.abs(Qz) * h, 1)
        dist2 = np.sum(np.clip(0.0, lo, hi) ** 2, 1)
        return np.maximum(qz - lin - _SUM * (abs(qz) + lin), lam * dist2 * (1 - np.sign(lam) * _SUM))

    def _q_matrix(self, system):
        """`Q = -(A^T P + P A)` and a rigorous lower bound of its smallest eigenvalue (may be <= 0)."""
        key = ("Q", id(system))
        if key not in self._tapes:
            A = system.A
            Q = -(A.T @ self.P + self.P @ A)
            Q = 0.5 * (Q + Q.T)
            lam = np.linalg.eigvalsh(Q)[0]
            # eigenvalue error of the computed Q (and of Q itself from round-off of A, P): Weyl + slack
            lam -= _EIG * np.linalg.norm(Q, 2) + 4 * self.n * np.finfo(float).eps * (
                np.linalg.norm(A, 2) * self.lam_max)
            # |x^T (Q_exact - Q_float) x| <= q_err ||x||^2: round-off of the products A^T P, P A and their sum
            q_err = 8 * self.n * np.finfo(float).eps * np.linalg.norm(A, 2) * self.lam_max
            self._tapes[key] = (Q, lam, q_err)
        return self._tapes[key]

    def _taylor_upper(self, system, lo, hi):
        """`g(x) = -x^T Q x + 2 (P x) . r(x)`, `r = f - A x`, `||r(x)|| <= (B2 / 2) ||x||^2` with B2 the
        rigorous sup of ||D2f|| over the box hull of all cells and the SEP (it contains every segment [0, x])."""
        from certroa.systems.bounds import hess_norm

        Q, lam, q_err = self._q_matrix(system)
        z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        q_lo = self._quad_lower(Q, lam, lo, hi) - q_err * np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2, 1)
        hull_lo, hull_hi = np.minimum(lo.min(0), 0.0), np.maximum(hi.max(0), 0.0)
        b2 = float(hess_norm(system, hull_lo[None], hull_hi[None])[0])
        Pz = z @ self.P
        px_sup = np.minimum(np.linalg.norm(Pz, axis=1) + self.lam_max * np.linalg.norm(h, axis=1),
                            np.linalg.norm(np.abs(Pz) + h @ self.absP, axis=1))
        x_sup2 = np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2, 1)
        return (-q_lo + px_sup * b2 * x_sup2) * (1 + _SUM) + 1e-300
