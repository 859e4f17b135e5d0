"""The quadratic candidate's bounds stay rigorous for an ill-conditioned P (round-off checked with exact arithmetic).

An ellipsoid thin along one axis (cond(P) = 1e12) is what a user P or an optimised P can look like: the float
inverse of P is then off by about cond(P) eps, and `z^T P z` cancels along the thin axis.
"""

from __future__ import annotations

from fractions import Fraction

import mpmath
import numpy as np

from certroa.certificates.quadratic.candidate import QuadraticCandidate


def _thin_P(cond=1e12, angle=0.5):
    c, s = np.cos(angle), np.sin(angle)
    U = np.array([[c, -s], [s, c]])
    P = U @ np.diag([1.0, 1.0 / cond]) @ U.T
    return 0.5 * (P + P.T)


def _exact_quadratic(P, x):
    F = [[Fraction(float(v)) for v in row] for row in P]
    X = [Fraction(float(v)) for v in x]
    return sum(X[i] * F[i][j] * X[j] for i in range(len(X)) for j in range(len(X)))


def test_sublevel_box_covers_the_exact_bounding_box():
    cand = QuadraticCandidate(_thin_P())
    mp = mpmath.MPContext()
    mp.prec = 300
    Pi = mp.inverse(mp.matrix([[mp.mpf(float(v)) for v in row] for row in cand.P]))
    for c in (1e-6, 1.0, 3.7e4):
        lo, hi = cand.sublevel_box(c)
        for i in range(2):
            exact = mp.sqrt(mp.mpf(c) * Pi[i, i])
            assert hi[i] >= exact and lo[i] <= -exact


def test_value_bounds_with_cancellation_along_the_thin_axis(rng):
    P = _thin_P()
    cand = QuadraticCandidate(P)
    thin = np.linalg.eigh(cand.P)[1][:, 0]  # the eigenvector of the small eigenvalue
    z = np.outer(rng.uniform(1e2, 1e4, 300), thin) + rng.normal(scale=1e-9, size=(300, 2))
    for h in (0.0, 1e-12):
        lo, hi = z - h, z + h
        cb = cand.cell_bounds(lo, hi)
        for k in range(z.shape[0]):
            corners = [(lo[k, 0], lo[k, 1]), (lo[k, 0], hi[k, 1]), (hi[k, 0], lo[k, 1]), (hi[k, 0], hi[k, 1])]
            vals = [_exact_quadratic(cand.P, x) for x in corners + [tuple(z[k])]]
            assert cb.v_lo[k] <= min(vals) and cb.v_hi[k] >= max(vals)
