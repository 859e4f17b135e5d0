"""Purpose-built systems and a quartic candidate for the verifier's mutation tests (test-only helpers).

* `ring_system`: `r' = -k (r^2 - r1^2)(r^2 - r2^2) r` plus a rotation: the SEP's basin is the disk r < r1;
  states with r > r1 go to the stable limit cycle r = r2 (labelled unstable by the oracle).
* `disk_system`: `x' = (|x|^2 / a^2 - 1) x + omega * |x|^2 J x`: ROA is the open disk r < a (unstable
  limit cycle at r = a), with fast tangential flow near it.
* `QuarticCandidate`: `V = sum_i x_i^4` with exact cell bounds (each term is monotone in |x_i|); its sublevel
  sets are squircles whose corners poke out of a disk first, inside one corner cell of the verifier grid.
* `DentCandidate`: `V = |x|^2` with a narrow C^2 dent where grad V turns sharply (mutation (a), region level).
* `kink_system`: `f = -(1 - w(x)) x`, w a tent peaked at a grid vertex p (mutation (b), region level).
* `CandidateSublevel`: the set `{V <= c}` of a candidate, sampled like a region (`certroa.testing.region_samples`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from certroa.certificates import Candidate, CellBounds
from certroa.systems import generic


def ring_system(r1=0.2, r2=0.4, k=10.0, omega=1.0):
    def f(x):
        s = x[0] ** 2 + x[1] ** 2
        rho = -k * (s - r1**2) * (s - r2**2)
        return ca.vertcat(rho * x[0] - omega * s * x[1], rho * x[1] + omega * s * x[0])
    return generic(f, 2, name="ring")


def disk_system(a=1.0, omega=1.0):
    def f(x):
        s = x[0] ** 2 + x[1] ** 2
        rho = s / a**2 - 1.0
        return ca.vertcat(rho * x[0] - omega * s * x[1], rho * x[1] + omega * s * x[0])
    return generic(f, 2, name="disk")


def kink_system(p: float, r: float = 0.2, delta: float = 0.03):
    """`f(x) = -(1 - w(x)) x`, `w = (1 + delta) max(0, 1 - |x - (p, p)|_1 / r)`: a Lipschitz field (written with
    fabs) that is `-x` outside the l1 ball of radius r around `(p, p)`.

    With `V = |x|^2`, `Vdot = -2 (1 - w) |x|^2` is `>= 0` only on the small diamond `w >= 1` around the kink
    (`|x - (p, p)|_1 <= r delta / (1 + delta)`); there `f` points outwards, and the diamond's boundary is a curve
    of equilibria, so those states and the radial shadow behind them never reach the SEP.  Around the kink
    `grad Vdot` points along the cell diagonals towards (p, p), with `||grad Vdot||_2` close to the verifier's
    Lipschitz constant: the rise over a cell with corner (p, p) is about `sqrt 2` times `L_g` times the l-inf
    half-width, the margin that mutation (b) drops.
    """
    def f(x):
        t = 1 - (ca.fabs(x[0] - p) + ca.fabs(x[1] - p)) / r
        w = (1 + delta) * 0.5 * (t + ca.fabs(t))  # (1 + delta) max(0, t)
        return ca.vertcat(-x[0] * (1 - w), -x[1] * (1 - w))
    return generic(f, 2, name="kink")


class QuarticCandidate(Candidate):
    """`V(x) = sum_i x_i^4`."""

    def __init__(self, n: int):
        self.n = n

    def value(self, X):
        return np.sum(np.asarray(X, float) ** 4, 1)

    def grad(self, X):
        return 4.0 * np.asarray(X, float) ** 3

    def cell_bounds(self, lo, hi):
        near = np.clip(0.0, lo, hi)
        far = np.maximum(np.abs(lo), np.abs(hi))
        s = 1 + 1e-12
        return CellBounds(np.sum(near**4, 1) / s, np.sum(far**4, 1) * s,
                          4.0 * np.linalg.norm(far**3, axis=1) * s, 12.0 * np.max(far**2, 1) * s)

    def sublevel_box(self, c):
        half = (max(c, 0.0) ** 0.25) * (1 + 1e-9) * np.ones(self.n)
        return -half, half


# -- a quadratic candidate with a narrow C^2 dent (mutation (a), Hessian term dropped) ----------------------
# bump phi(u) = (1 - |u|^2)^3 on |u| < 1 (0 outside; C^2 since (1 - s)^3 has a double zero of its derivative at s = 1):
#   grad phi = -6 u (1 - s)^2,  |grad phi| = 6 t (1 - t^2)^2 <= 6 / sqrt(5) * 16 / 25 = 1.7173 (max at t = 1/sqrt 5);
#   Hess phi = -6 (1 - s)^2 I + 24 (1 - s) u u^T: eigenvalues -6 (1 - s)^2 and (1 - s)(30 s - 6), |.| <= 6.
_PHI_GRAD, _PHI_HESS = 1.7174, 6.0


class DentCandidate(Candidate):
    """`V(x) = |x|^2 - a phi((x - x0) / w)`, phi the C^2 bump above: a disk-like candidate whose gradient
    turns sharply inside the small ball `|x - x0| < w` (the dent).

    Rigorous cell bounds (boxes `[lo, hi]`): with `q(x) = |x|^2` exactly bounded by the nearest and farthest
    points of the box, and `meet = dist(x0, box) < w` (the box touches the dent's support),
    `v in [q_lo - a meet, q_hi]`, `||grad V|| <= 2 |x|_max + meet a 1.7174 / w`,
    `||Hess V|| <= 2 + meet 6 a / w^2`.  `V >= |x|^2 - a` gives `sublevel_box(c) = [-sqrt(c + a), sqrt(c + a)]^n`.
    """

    def __init__(self, x0, a: float, w: float):
        self.x0, self.a, self.w = np.asarray(x0, float), float(a), float(w)
        self.n = self.x0.size

    def value(self, X):
        X = np.asarray(X, float)
        U = (X - self.x0) / self.w
        s = np.sum(U * U, 1)
        return np.sum(X * X, 1) - self.a * np.where(s < 1, (1 - np.minimum(s, 1)) ** 3, 0.0)

    def grad(self, X):
        X = np.asarray(X, float)
        U = (X - self.x0) / self.w
        s = np.minimum(np.sum(U * U, 1), 1.0)
        return 2 * X + (6 * self.a / self.w) * U * ((1 - s) ** 2)[:, None]

    def cell_bounds(self, lo, hi):
        near0, far = np.clip(0.0, lo, hi), np.maximum(np.abs(lo), np.abs(hi))
        meet = (np.linalg.norm(np.clip(self.x0, lo, hi) - self.x0, axis=1) < self.w * (1 + 1e-9)).astype(float)
        s = 1 + 1e-12
        q_lo, q_hi = np.sum(near0**2, 1), np.sum(far**2, 1)
        return CellBounds(q_lo / s - self.a * meet * s, q_hi * s,
                          (2 * np.sqrt(q_hi) + meet * self.a * _PHI_GRAD / self.w) * s,
                          (2 + meet * _PHI_HESS * self.a / self.w**2) * s * np.ones(lo.shape[0]))

    def sublevel_box(self, c):
        half = np.sqrt(max(c + self.a, 0.0)) * (1 + 1e-9) * np.ones(self.n)
        return -half, half


class CandidateSublevel:
    """Duck-typed region `{x : V(x) <= c}` of a candidate (`contains`, `bounding_box`): the set a verifier verdict
    for the level c speaks about.  The bounding box is the candidate's rigorous `sublevel_box(c)`."""

    def __init__(self, candidate, c: float):
        self.candidate, self.c, self.n = candidate, float(c), candidate.n
        box = candidate.sublevel_box(self.c)
        if box is None:
            raise TypeError("CandidateSublevel needs a candidate with sublevel_box")
        self._box = (np.asarray(box[0], float), np.asarray(box[1], float))

    def bounding_box(self):
        return self._box

    def contains(self, X):
        return self.candidate.value(np.atleast_2d(np.asarray(X, float))) <= self.c
