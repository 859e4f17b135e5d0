"""Linear change of coordinates x = T y: the substituted graph is T^-1 f(T y); a proof in y holds in x."""

import numpy as np
import pytest

import certroa
from certroa.certificates import QuadraticCandidate, lqr_matrix, sep_neighbourhood, verify_level
from certroa.certificates.quadratic import pull_back_quadratic, pulled_back_region, push_exclusion
from certroa.errors import ModelError
from certroa.systems.transform import inverse_error, linear_change, to_x, to_y
from certroa.testing import check_certifier


@pytest.fixture(scope="module")
def case2():
    return certroa.load_case("case2")


def test_transformed_field_is_conjugate(case2):
    rng = np.random.default_rng(0)
    T = rng.standard_normal((4, 4)) + 3 * np.eye(4)
    sy = linear_change(case2, T)
    Y = rng.uniform(-0.3, 0.3, (500, 4))
    expected = np.linalg.solve(T, case2.f(Y @ T.T).T).T  # T^-1 f(T y), independent numpy solve
    assert np.allclose(sy.f(Y), expected, rtol=1e-10, atol=1e-12)
    assert np.allclose(sy.A, np.linalg.solve(T, case2.A @ T), atol=1e-10)
    assert np.allclose(to_x(sy, to_y(sy, Y)), Y)
    # interval replay of the substituted graph encloses the point values
    lo, hi = Y - 0.01, Y + 0.01
    flo, fhi = sy.f_interval(lo, hi)
    Z = lo + rng.uniform(0, 1, Y.shape) * (hi - lo)
    assert np.all((flo <= sy.f(Z)) & (sy.f(Z) <= fhi))
    assert sy.evaluation == case2.evaluation and sy.settings == case2.settings
    assert 0 < sy.meta["field_rel_error"] < 1e-12 and sy.meta["linear_change"]["parent"] == "case2"


def test_bad_T_is_refused(case2):
    with pytest.raises(ModelError, match="T must be"):
        linear_change(case2, np.eye(3))
    with pytest.raises(ModelError, match="singular"):
        inverse_error(np.ones((2, 2)), np.eye(2))


def test_certificate_proven_in_whitened_coordinates_is_sound_in_x():
    s = certroa.load_case("case1")
    P = lqr_matrix(s)
    T = np.linalg.inv(np.linalg.cholesky(P)).T  # P = L L^T, T = L^-T: {x^T P x <= c} becomes a ball in y
    sy = linear_change(s, T)
    Py = T.T @ P @ T
    assert np.allclose(Py, np.eye(2), atol=1e-12)
    Ey = push_exclusion(sy, sep_neighbourhood(s))
    v = verify_level(sy, QuadraticCandidate(Py), 0.2, exclude=Ey)
    assert v.verified
    Px, cx = pull_back_quadratic(sy, Py, v.c)
    assert np.allclose(Px, P, rtol=1e-10) and 0 < v.c - cx < 1e-9 * v.c
    region = pulled_back_region(sy, Py, v, method="lqr_whitened", exclude=Ey)
    assert np.allclose(region.P, Px) and region.c == cx and region.kind == "verified"
    # the recorded exclusion is the y-set; the decrease check runs in x, outside the x-exclusion it came from
    check_certifier(s, region, n=10_000, seed=4, exclude=sep_neighbourhood(s))
    # the pulled-back set is the pushed-forward one: states of the x-region land in the y-ball
    X = np.random.default_rng(1).uniform(-1, 1, (20_000, 2))
    inside = region.contains(X)
    assert inside.sum() > 100 and np.all(np.sum(to_y(sy, X[inside]) ** 2, 1) <= v.c * (1 + 1e-9))
