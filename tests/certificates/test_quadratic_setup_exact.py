"""QuadraticCandidate's construction checks and `sublevel_box` in each of its three regimes, against exact values.

`sublevel_box(c)` is `|x_i| <= sqrt(c (P^-1)_ii)`, with the float inverse M corrected by `||M|| d / (1 - d)` when
`d >= ||I - M P||` is below 1/2, else `sqrt(c / lambda_min)` when lambda_min(P) is safely positive, else None.
Each regime is reached by a P built for it (its d and lambda_min asserted), the box compared with the documented
formula and with `(P^-1)_ii` of the float P computed by mpmath at 300 bits.
"""

from __future__ import annotations

import mpmath
import numpy as np
import pytest

from certroa.certificates.quadratic.candidate import QuadraticCandidate
from certroa.errors import ConfigError

EIG = 1e-9
EPS = np.finfo(float).eps


def _rotated(n, eigenvalues, seed):
    U = np.linalg.qr(np.random.default_rng(seed).standard_normal((n, n)))[0]
    P = U @ np.diag(eigenvalues) @ U.T
    return 0.5 * (P + P.T)


def _d(cand):
    """The documented bound `d >= ||I - M P||_2` (residual plus its round-off)."""
    n, M = cand.n, np.linalg.inv(cand.P)
    return (np.linalg.norm(np.eye(n) - M @ cand.P, 2) + (n + 2) * EPS * np.linalg.norm(np.abs(M) @ cand.absP, 2)
            + n * EPS) * (1 + 1e-9)


def _exact_half(cand, c):
    mp = mpmath.MPContext()
    mp.prec = 300
    Pi = mp.inverse(mp.matrix([[mp.mpf(float(v)) for v in row] for row in cand.P]))
    return [mp.sqrt(mp.mpf(c) * Pi[i, i]) for i in range(cand.n)]


def test_construction_refuses_a_non_square_or_semidefinite_P():
    for bad in (np.ones((2, 3)), np.ones(3), np.ones((2, 2, 2))):
        with pytest.raises(ConfigError, match="square"):
            QuadraticCandidate(bad)
    with pytest.raises(ConfigError, match="positive definite"):
        QuadraticCandidate(np.diag([0.0, 1.0]))  # smallest eigenvalue exactly 0: not definite
    with pytest.raises(ConfigError, match=r"eigenvalue -1\)"):  # the message names the smallest eigenvalue
        QuadraticCandidate(np.diag([2.0, -1.0]))


def test_eigenvalue_and_factor_allowances_are_the_documented_ones():
    """Eigenvalues 0.01 .. 10 (below 1 too, where a clipped square root would show): lam_min, lam_max, the
    factor R and its allowance r_err, exactly as documented (rtol 1e-15, no absolute slack)."""
    cand = QuadraticCandidate(_rotated(4, [0.01, 0.3, 2.0, 10.0], seed=2))
    eig = np.linalg.eigvalsh(cand.P)
    err = 8 * 4 * EPS * eig[-1]
    np.testing.assert_allclose([cand.lam_min, cand.lam_max], [eig[0] * (1 - EIG) - err, eig[-1] * (1 + EIG) + err],
                               rtol=1e-15, atol=0)
    np.testing.assert_allclose(cand.R.T @ cand.R, cand.P, rtol=0, atol=1e-14)
    lam = np.linalg.eigvalsh(cand.P)
    r_err = (np.linalg.norm(cand.P - cand.R.T @ cand.R, "fro") + 8 * 6 * EPS * np.sum(np.abs(lam))) * (1 + 1e-9)
    np.testing.assert_allclose(cand.r_err, r_err, rtol=1e-14, atol=0)


def test_sublevel_box_of_no_set_and_of_the_origin():
    cand = QuadraticCandidate(np.diag([2.0, 0.5, 1.0]))
    assert cand.sublevel_box(float("nan")) is None
    for c in (-1.0, 0.0):
        lo, hi = cand.sublevel_box(c)
        assert lo.shape == hi.shape == (3,) and np.all(lo == 0) and np.all(hi == 0)
    lo, hi = cand.sublevel_box(2.0)
    np.testing.assert_allclose(hi, np.sqrt(2.0 / np.array([2.0, 0.5, 1.0])) * (1 + EIG), rtol=1e-14)  # exact M
    np.testing.assert_array_equal(lo, -hi)


def test_sublevel_box_corrects_a_float_inverse_that_is_far_off():
    """cond(P) = 3e14: `d ~ 0.28`, so the correction `||M|| d / (1 - d)` is as large as `M_ii` itself."""
    cand = QuadraticCandidate(_rotated(2, [1.0, 1 / 3e14], seed=1))
    d = _d(cand)
    assert 0.1 < d < 0.5
    M = np.linalg.inv(cand.P)
    c = 3.0
    lo, hi = cand.sublevel_box(c)
    want = np.sqrt(c * (np.diag(M) + np.linalg.norm(M, 2) * (1 + 1e-9) * d / (1 - d))) * (1 + EIG)
    np.testing.assert_allclose(hi, want, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(lo, -hi)
    assert all(hi[i] >= e for i, e in enumerate(_exact_half(cand, c)))


def test_sublevel_box_falls_back_to_the_smallest_eigenvalue():
    """n = 20, cond(P) ~ 2.4e13: lambda_min(P) is still safely positive but `d >= 1/2`: `sqrt(c / lam_min)`."""
    n = 20
    lim = 1 / (8 * n * EPS)
    rng = np.random.default_rng(1)
    U = np.linalg.qr(rng.standard_normal((n, n)))[0]
    ev = np.geomspace(1, 1 / (0.6 * lim), n)
    ev[1:-1] = rng.choice([1, 1 / (0.6 * lim)], n - 2)
    P = U @ np.diag(ev) @ U.T
    cand = QuadraticCandidate(0.5 * (P + P.T))
    assert _d(cand) >= 0.5 and cand.lam_min > 0
    lo, hi = cand.sublevel_box(2.0)
    np.testing.assert_allclose(hi, np.sqrt(2.0 / cand.lam_min) * (1 + EIG), rtol=1e-15, atol=0)
    np.testing.assert_array_equal(lo, -hi)
    assert all(hi[i] >= e for i, e in enumerate(_exact_half(cand, 2.0)))


def test_sublevel_box_is_none_without_a_rigorous_bound():
    """cond(P) = 3e15 (n = 2): `d > 1` (the correction would be negative) and lambda_min is not safely > 0."""
    cand = QuadraticCandidate(_rotated(2, [1.0, 1 / 3e15], seed=0))
    assert _d(cand) > 1 and cand.lam_min <= 0 and np.all(np.isfinite(np.linalg.inv(cand.P)))
    assert cand.sublevel_box(1.0) is None
