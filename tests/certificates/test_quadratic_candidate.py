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


def test_contract_keeps_every_point_of_the_sublevel_set(case2):
    rng = np.random.default_rng(2)
    P = lqr_matrix(case2)
    cand, c = QuadraticCandidate(P), 0.3
    half = cand.sublevel_box(c)[1]
    z = rng.uniform(-half, half, (400, 4))
    h = rng.uniform(0.02, 0.5, (400, 4)) * half
    lo, hi = z - h, z + h
    clo, chi = cand.contract(lo, hi, c)
    empty = np.any(clo > chi, axis=1)
    shrunk = 0
    for k in range(lo.shape[0]):
        X = rng.uniform(lo[k], hi[k], (3000, 4))
        inS = X[cand.value(X) <= c]
        if empty[k]:
            assert inS.shape[0] == 0
            continue
        assert np.all(clo[k] >= lo[k]) and np.all(chi[k] <= hi[k])
        assert np.all((inS >= clo[k]) & (inS <= chi[k]))
        shrunk += np.prod((chi[k] - clo[k]) / (hi[k] - lo[k])) < 0.9
    assert empty.sum() > 20 and shrunk > 20  # it does contract, not just return the cell
    # the eigen-factor lower bound of V is rigorous and beats the centred form on thin cells
    cb = cand.cell_bounds(lo, hi)
    X = lo + rng.uniform(0, 1, (lo.shape[0], 4)) * (hi - lo)
    assert np.all(cb.v_lo <= cand.value(X))


def test_second_order_lie_bound_encloses_and_tightens(case2):
    rng = np.random.default_rng(3)
    P = lqr_matrix(case2)
    z = rng.uniform(-0.6, 0.6, (300, 4))
    lo, hi = z - 0.03, z + 0.03
    second, first = QuadraticCandidate(P), QuadraticCandidate(P, second_order=False)
    u2, u1 = second.lie_upper(case2, lo, hi), first.lie_upper(case2, lo, hi)
    assert not np.any((u1 < 0) & (u2 >= 0))  # everything the first-order bounds prove stays proven
    assert np.all((u2 < 0) | (u2 <= u1)) and np.mean(u2 < 0) > np.mean(u1 < 0) + 0.05
    for k in range(lo.shape[0]):
        X = np.vstack([rng.uniform(lo[k], hi[k], (300, 4)), lo[k], hi[k]])
        assert second.lie(case2, X).max() <= u2[k]


def test_level_multiplier_bound_covers_the_sublevel_part(case2):
    # boxes straddling {V = c}: with the level the bound is of g on box ∩ {V <= c} only (it may drop below the
    # max over the whole box, never below the max over that part), and it is lower on some boxes
    rng = np.random.default_rng(4)
    P = lqr_matrix(case2)
    cand = QuadraticCandidate(P)
    d = rng.standard_normal((200, 4))
    c = 3.0  # near the LQR decrease limit, where g grows outwards along grad V
    z = d / np.sqrt(np.einsum("mi,ij,mj->m", d, P, d))[:, None] * np.sqrt(c)  # on the level set
    lo, hi = z - 0.04, z + 0.04
    plain, mult = cand.lie_upper(case2, lo, hi), cand.lie_upper(case2, lo, hi, level=c)
    assert np.all(mult <= plain) and np.mean(mult < plain) > 0.05  # 15 % measured
    for k in range(lo.shape[0]):
        X = np.vstack([rng.uniform(lo[k], hi[k], (400, 4)), lo[k], hi[k]])
        X = X[cand.value(X) <= c]
        if X.shape[0]:
            assert cand.lie(case2, X).max() <= mult[k]
