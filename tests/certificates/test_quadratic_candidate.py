"""QuadraticCandidate: every rigorous cell bound encloses dense samples of its cell (never the other way)."""

import numpy as np
import pytest

import certroa
from certroa.certificates import QuadraticCandidate, lqr_matrix
from certroa.errors import ConfigError


@pytest.fixture(scope="module")
def case2():
    return certroa.load_case("case2")


def _cells(rng, n, m, scale):
    z = rng.uniform(-scale, scale, (m, n))
    h = rng.uniform(0.001, 0.1 * scale, (m, n))
    return z - h, z + h


def test_cell_bounds_enclose_samples(case2):
    rng = np.random.default_rng(1)
    cand = QuadraticCandidate(lqr_matrix(case2))
    lo, hi = _cells(rng, 4, 200, 0.5)
    cb = cand.cell_bounds(lo, hi)
    lie = cand.lie_upper(case2, lo, hi)
    for k in range(lo.shape[0]):
        X = rng.uniform(lo[k], hi[k], (400, 4))
        X = np.vstack([X, lo[k], hi[k]])
        V = cand.value(X)
        assert cb.v_lo[k] <= V.min() and V.max() <= cb.v_hi[k]
        assert np.linalg.norm(cand.grad(X), axis=1).max() <= cb.grad_sup[k]
        assert cand.lie(case2, X).max() <= lie[k]
    assert np.allclose(cb.hess_sup, 2 * np.linalg.eigvalsh(cand.P)[-1], rtol=1e-8)
    # bounds are not vacuous: the V interval shrinks with the cell
    assert np.median((cb.v_hi - cb.v_lo) / np.maximum(cb.v_hi, 1e-12)) < 1.5


def test_sublevel_box_is_the_bounding_box(case2):
    cand = QuadraticCandidate(lqr_matrix(case2))
    lo, hi = cand.sublevel_box(0.7)
    Pinv = np.linalg.inv(cand.P)
    for i in range(4):  # the extreme point of the ellipsoid along axis i lies on the box face
        x = Pinv[:, i] * np.sqrt(0.7 / Pinv[i, i])
        assert np.isclose(cand.value(x[None])[0], 0.7) and np.isclose(x[i], hi[i], rtol=1e-8)
        assert hi[i] >= x[i]


def test_rejects_indefinite_matrix():
    with pytest.raises(ConfigError, match="positive definite"):
        QuadraticCandidate(np.diag([1.0, -1.0]))
