"""ExpressionCandidate: its cell bounds enclose dense samples; point evaluations match the closed forms."""

import casadi as ca
import numpy as np
import pytest

import certroa
from certroa.certificates.expression import ExpressionCandidate
from certroa.errors import ConfigError
from certroa.systems import generic


@pytest.fixture(scope="module")
def smib():
    return certroa.load_case("case1")


def _V(x):  # a non-polynomial, non-convex C^2 V (trigonometric, like the SOS candidates on the original field)
    return 2 * (1 - ca.cos(x[0])) + 0.4 * ca.sin(x[0]) * x[1] + x[1] ** 2 + 0.3 * x[0] ** 4


def _dense(lo, hi, k=21):
    u = np.linspace(0, 1, k)
    g = np.stack(np.meshgrid(*[lo[i] + (hi[i] - lo[i]) * u for i in range(lo.size)], indexing="ij"), -1)
    return g.reshape(-1, lo.size)


def test_point_values_match_the_closed_form(smib, rng):
    cand = ExpressionCandidate(smib, _V)
    X = rng.uniform(-1, 1, (50, 2))
    v = 2 * (1 - np.cos(X[:, 0])) + 0.4 * np.sin(X[:, 0]) * X[:, 1] + X[:, 1] ** 2 + 0.3 * X[:, 0] ** 4
    g = np.column_stack([2 * np.sin(X[:, 0]) + 0.4 * np.cos(X[:, 0]) * X[:, 1] + 1.2 * X[:, 0] ** 3,
                         0.4 * np.sin(X[:, 0]) + 2 * X[:, 1]])
    np.testing.assert_allclose(cand.value(X), v, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(cand.grad(X), g, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(cand.lie(smib, X), np.sum(g * smib.f(X), 1), rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize("width", [0.02, 0.2, 0.8])
def test_cell_and_lie_bounds_enclose_dense_samples(smib, rng, width):
    cand = ExpressionCandidate(smib, _V)
    Z = rng.uniform(-0.8, 0.8, (12, 2))
    lo, hi = Z - width / 2, Z + width / 2
    cb = cand.cell_bounds(lo, hi)
    vb = cand.value_bounds(lo, hi)
    c = float(np.median(cand.value(Z)))
    plain, mult = cand.lie_upper(smib, lo, hi), cand.lie_upper(smib, lo, hi, level=c)
    for k in range(lo.shape[0]):
        X = _dense(lo[k], hi[k])
        v, g = cand.value(X), cand.lie(smib, X)
        gn = np.linalg.norm(cand.grad(X), axis=1)
        assert cb.v_lo[k] <= v.min() and v.max() <= cb.v_hi[k]
        assert vb[0][k] <= v.min() and v.max() <= vb[1][k]
        assert gn.max() <= cb.grad_sup[k]
        assert g.max() <= plain[k]
        inside = v <= c
        if inside.any():
            assert g[inside].max() <= mult[k]  # the multiplier bound holds on cell ∩ {V <= c}
    if width == 0.02:  # O(h^2) Taylor form: tight on small cells
        X = np.concatenate([_dense(a, b, 5) for a, b in zip(lo, hi, strict=True)]).reshape(12, -1, 2)
        true = np.array([cand.lie(smib, x).max() for x in X])
        assert np.all(plain - true < 0.05 * np.abs(true) + 1e-4)


def test_hessian_bound_encloses_the_exact_hessian(rng):
    system = generic(lambda x: ca.vertcat(-x[0] + x[1] ** 2, -x[1]), 2)
    cand = ExpressionCandidate(system, lambda x: x[0] ** 4 + x[0] * x[1] ** 2 + x[1] ** 2)
    lo = np.array([[-0.5, -0.5], [0.1, 0.3]])
    hi = np.array([[0.5, 0.5], [0.2, 0.6]])
    cb = cand.cell_bounds(lo, hi)
    for k in range(2):
        X = _dense(lo[k], hi[k], 11)
        H = np.array([[[12 * a * a, 2 * b], [2 * b, 2 * a + 2]] for a, b in X])
        assert np.linalg.norm(H, 2, axis=(1, 2)).max() <= cb.hess_sup[k]


def test_bad_V_is_refused_at_the_boundary(smib):
    p = ca.SX.sym("p")
    with pytest.raises(ConfigError, match="not all the state"):
        ExpressionCandidate(smib, smib.x_sym[0] * p)
    with pytest.raises(ConfigError, match="scalar"):
        ExpressionCandidate(smib, smib.x_sym)
    with pytest.raises(ConfigError, match="fabs"):
        ExpressionCandidate(smib, ca.fabs(smib.x_sym[0]))
