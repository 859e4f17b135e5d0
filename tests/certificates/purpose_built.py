"""Purpose-built systems and a quartic candidate for the verifier's mutation tests (test-only helpers).

* `ring_system`: `r' = -k (r^2 - r1^2)(r^2 - r2^2) r` plus a rotation: the SEP's basin is the disk r < r1;
  states with r > r1 go to the stable limit cycle r = r2 (labelled unstable by the oracle).
* `disk_system`: `x' = (|x|^2 / a^2 - 1) x + omega * |x|^2 J x`: ROA is the open disk r < a (unstable
  limit cycle at r = a), with fast tangential flow near it.
* `QuarticCandidate`: `V = sum_i x_i^4` with exact cell bounds (each term is monotone in |x_i|); its sublevel
  sets are squircles whose corners poke out of a disk first, inside one corner cell of the verifier grid.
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
