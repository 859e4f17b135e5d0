"""The unsound paths of issue #14 (a)-(c), each built from the issue's example; each test failed before the fix.

(a) NaN bounds read as "linear": `x1' = -x1 + 1e-300 (exp(800 x1) - 0.5 exp(800 x1))`, `x2' = -x2`.  For
    `x1 >= 0.9`, `x1' = -x1 + 0.5e-300 exp(800 x1) > 0` and grows with x1, so the trajectory from (0.9, 0)
    diverges; before, `sep_neighbourhood` and `certify_quadratic` returned verified sets containing it.
(b) f(0) != 0 tolerated: `x1' = -x1 + 1e9 x1^2 + 5e-10` has no real equilibrium (discriminant 1 - 2 < 0), yet a
    verified SEP neighbourhood and quadratic level came back.
(c) `x^T Q x` bounded below as if Q >= 0: a user P on the pendulum with `A^T P + P A` indefinite; the Lie bound
    was exceeded by the sampled Vdot on hundreds of 4000 cells.
"""

from __future__ import annotations

import numpy as np
import pytest

from certroa.certificates import certify_quadratic, sep_neighbourhood
from certroa.certificates.quadratic.candidate import QuadraticCandidate
from certroa.certificates.verifier import verify_level
from certroa.errors import ModelError, VerificationError
from certroa.settings import VerifierSettings
from certroa.systems.bounds import bounds_ball, f_norm, hess_norm
from certroa.systems.generic import from_equations

UNSTABLE = np.array([[0.9, 0.0]])


@pytest.fixture(scope="module")
def overflow_system():
    return from_equations(["-x1 + 1e-300*(exp(800*x1) - 0.5*exp(800*x1))", "-x2"], name="overflow")


def test_overflowing_bounds_are_inf_not_nan(overflow_system):
    assert bounds_ball(overflow_system, 1.0).d2f == np.inf
    lo, hi = np.array([[0.5, -0.1]]), np.array([[1.0, 0.1]])
    assert f_norm(overflow_system, lo, hi)[0] == np.inf and hess_norm(overflow_system, lo, hi)[0] == np.inf


def test_the_state_claimed_before_really_diverges(overflow_system):
    """The exact field there, `-x1 + 0.5e-300 exp(800 x1)`, written in the log domain (in float64 the graph gives
    inf - inf = NaN at x1 = 0.9): positive and increasing, so x1 only grows from 0.9 on."""
    x = np.linspace(0.9, 1.5, 50)
    f1 = -x + np.exp(800 * x + np.log(0.5e-300))
    assert np.all(f1 > 0) and np.all(np.diff(f1) > 0)
    assert np.isnan(overflow_system.f(UNSTABLE)[0, 0])


def test_sep_neighbourhood_excludes_the_diverging_state(overflow_system):
    E = sep_neighbourhood(overflow_system)
    assert np.isfinite(E.evidence["B2"]) and not E.contains(UNSTABLE)[0]


def test_certified_quadratic_level_excludes_the_diverging_state(overflow_system):
    region = certify_quadratic(overflow_system, np.eye(2), max_cells=200_000)
    assert region.status == "verified" and not region.contains(UNSTABLE)[0]


def test_verifier_refuses_a_level_containing_the_diverging_state(overflow_system):
    E = sep_neighbourhood(overflow_system)
    v = verify_level(overflow_system, QuadraticCandidate(np.eye(2)), 0.81, exclude=E,
                     settings=VerifierSettings(max_cells=50_000))
    assert not v.verified


def test_no_finite_second_derivative_bound_means_no_neighbourhood():
    s = from_equations(["-x1 + 1e-300*exp(1e5*x1)", "-x2"], name="always_overflows")
    with pytest.raises(VerificationError, match="Taylor bound"):
        sep_neighbourhood(s)


@pytest.fixture(scope="module")
def no_equilibrium():
    return from_equations(["-x1 + 1e9*x1**2 + 5e-10", "-x2"], name="no_equilibrium")


def test_a_field_without_equilibrium_is_built_but_never_certified(no_equilibrium):
    assert no_equilibrium.n == 2  # the cheap |f(0)| < 1e-9 check at construction passes
    with pytest.raises(ModelError, match="no equilibrium"):
        sep_neighbourhood(no_equilibrium)
    with pytest.raises(ModelError, match="equilibrium"):
        certify_quadratic(no_equilibrium, np.eye(2), max_cells=20_000)


def test_sep_neighbourhood_is_built_around_a_nearby_equilibrium():
    s = from_equations(["-x1 + 1e9*x1**2 + 1e-10", "-x2"], name="offset_equilibrium")
    E = sep_neighbourhood(s)
    lo, hi = s.equilibrium_box
    x_star = (1 - np.sqrt(1 - 0.4)) / 2e9  # the root near 0 of 1e9 x^2 - x + 1e-10
    assert lo[0] <= x_star <= hi[0] and E.contains(np.array([[x_star, 0.0]]))[0]
    # V = |x|^2 decreases towards x* only; on the ellipsoid's boundary it must still decrease
    theta = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    X = np.sqrt(E.c / E.P[0, 0]) * np.stack([np.cos(theta), np.sin(theta)], 1)
    U = X - np.array([x_star, 0.0])
    assert np.all(np.einsum("mi,ij,mj->m", U, E.P, s.f(X)) < 0)


# -- (c) indefinite Q ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def pendulum():
    return from_equations(["x2", "-sin(x1) - 0.5*x2"], name="pendulum")


def _cells(rng, m=4000):
    z = rng.uniform(-1.5, 1.5, (m, 2))
    h = rng.uniform(0.01, 0.3, (m, 2))
    return z - h, z + h


def _dense(lo, hi, rng, k=200):
    """k uniform points per cell plus its 4 corners: `(m, k + 4, 2)`."""
    U = lo[:, None] + rng.uniform(0, 1, (lo.shape[0], k, 2)) * (hi - lo)[:, None]
    corners = np.stack([np.stack([np.where(b & 1, hi[:, 0], lo[:, 0]), np.where(b & 2, hi[:, 1], lo[:, 1])], 1)
                        for b in range(4)], 1)
    return np.concatenate([U, corners], 1)


def test_user_P_with_indefinite_lyapunov_derivative(pendulum, rng):
    P = np.array([[1.0, 0.0], [0.0, 3.0]])
    cand = QuadraticCandidate(P)
    Q, lam, _ = cand._q_matrix(pendulum)
    assert lam < 0 < np.linalg.eigvalsh(Q)[-1]  # Q = -(A^T P + P A) is indefinite
    lo, hi = _cells(rng)
    X = _dense(lo, hi, rng)
    vdot = cand.lie(pendulum, X.reshape(-1, 2)).reshape(lo.shape[0], -1).max(1)
    for name, bound in (("lie_upper", cand.lie_upper(pendulum, lo, hi)),
                        ("mean-value remainder", cand._remainder_upper(pendulum, lo, hi)),
                        ("Taylor remainder", cand._taylor_upper(pendulum, lo, hi))):
        assert np.sum(vdot > bound) == 0, name
    q = np.einsum("mki,ij,mkj->mk", X, Q, X).min(1)
    assert np.all(q >= cand._quad_lower(Q, lam, lo, hi))


@pytest.mark.parametrize("seed", range(3))
def test_quadratic_form_lower_bound_for_any_symmetric_Q(seed):
    rng = np.random.default_rng(seed)
    n = 3
    B = rng.normal(size=(n, n))
    Q = 0.5 * (B + B.T)
    lam = np.linalg.eigvalsh(Q)[0] - 1e-9
    z = rng.uniform(-2, 2, (2000, n))
    h = rng.uniform(0, 1, (2000, n))
    lo, hi = z - h, z + h
    X = lo[:, None] + rng.uniform(0, 1, (2000, 300, n)) * (hi - lo)[:, None]
    q = np.einsum("mki,ij,mkj->mk", X, Q, X).min(1)
    assert np.all(q >= QuadraticCandidate._quad_lower(Q, lam, lo, hi))
