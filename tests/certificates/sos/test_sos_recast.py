"""Exact recasting: F(z(x)) equals d/dt z(x) on the original field; the ideal reduction is the normal form."""

import casadi as ca
import numpy as np
import pytest

import certroa
from certroa.certificates.sos.poly import Poly, monomials, reduce_ideal
from certroa.certificates.sos.recast import recast
from certroa.errors import ModelError
from certroa.systems import generic


def _zdot_exact(system, R, X):
    Y, Yd = X @ R.T.T, system.f(X) @ R.T.T
    p = R.p
    return np.column_stack([np.cos(Y[:, :p]) * Yd[:, :p], np.sin(Y[:, :p]) * Yd[:, :p], Yd[:, p:]])


@pytest.mark.parametrize("name, angles", [("case1", 1), ("case2", 2), ("case3", 3)])
def test_recast_field_is_exact(name, angles, rng):
    system = certroa.load_case(name)  # case2's triangle is meshed, case3 radial
    R = recast(system)
    assert R.p == angles and R.k == system.n + angles
    X = rng.uniform(-2, 2, (200, system.n))
    F = np.column_stack([f(R.z_numpy(X)) for f in R.F])
    np.testing.assert_allclose(F, _zdot_exact(system, R, X), rtol=1e-10, atol=1e-12)
    Z = R.z_numpy(X)
    for si, ci in R.pairs:  # states lie on the variety s^2 + c^2 - 2c = 0
        np.testing.assert_allclose(Z[:, si] ** 2 + Z[:, ci] ** 2 - 2 * Z[:, ci], 0, atol=1e-12)


def test_polynomial_field_is_left_alone(rng):
    system = generic(lambda x: ca.vertcat(-x[1], x[0] + (x[0] ** 2 - 1) * x[1]), 2)
    R = recast(system)
    assert R.p == 0 and np.array_equal(R.T, np.eye(2))
    X = rng.uniform(-1, 1, (50, 2))
    np.testing.assert_allclose(np.column_stack([f(X) for f in R.F]), system.f(X), rtol=1e-12, atol=1e-14)


def test_integer_multiples_of_an_angle_expand(rng):
    system = generic(lambda x: ca.vertcat(x[1], -ca.sin(x[0]) - 0.2 * ca.sin(2 * x[0]) - 0.5 * x[1]), 2)
    R = recast(system)
    X = rng.uniform(-3, 3, (100, 2))
    np.testing.assert_allclose(np.column_stack([f(R.z_numpy(X)) for f in R.F]), _zdot_exact(system, R, X),
                               rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("field, match", [
    (lambda x: ca.vertcat(x[1], -x[0] - ca.sin(x[0] ** 2) - x[1]), "linear forms"),
    (lambda x: ca.vertcat(x[1], -ca.sin(x[0]) - 0.1 * ca.sin(np.sqrt(2) * x[0]) - x[1]), "integer combination"),
    (lambda x: ca.vertcat(x[1] - 0.1 * x[0], -ca.sin(x[0]) - x[1]), "outside sin/cos"),
    (lambda x: ca.vertcat(x[1], -ca.tanh(x[0]) - x[1]), "polynomials and sin/cos"),
])
def test_fields_without_an_exact_recasting_are_refused(field, match):
    with pytest.raises(ModelError, match=match):
        recast(generic(field, 2))


def test_reduction_is_the_normal_form_modulo_the_angle_ideal(rng):
    k, pairs = 3, [(0, 1)]  # z = (s, c, y)
    E = monomials(k, 4)
    q = Poly(E, rng.standard_normal(E.shape[0]))
    h = Poly(np.array([[2, 0, 0], [0, 2, 0], [0, 1, 0]]), np.array([1.0, 1.0, -2.0]))
    hq = reduce_ideal(h * q, pairs)  # members of the ideal reduce to 0 (up to float cancellation)
    assert np.abs(hq.c).max(initial=0.0) < 1e-12 * np.abs(q.c).max()
    r = reduce_ideal(q, pairs)
    assert r.E[:, 0].max() <= 1
    th = rng.uniform(-3, 3, 40)
    Z = np.column_stack([np.sin(th), 1 - np.cos(th), rng.uniform(-1, 1, 40)])
    np.testing.assert_allclose(r(Z), q(Z), rtol=1e-10, atol=1e-10)  # same values on the variety
