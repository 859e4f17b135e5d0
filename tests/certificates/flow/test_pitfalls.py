"""The pitfalls of issue #13, one test each: enclosed inverse of the orthogonal factor, entry tests (ellipsoid
bound without vertices, the neural set's domain box), one time per box, per-box determinism, re-simulation."""

import numpy as np
import pytest
from proven import proven

import certroa
from certroa.certificates.flow import FlowSettings, LohnerSet, TargetSet, TaylorStep, TaylorTapes, integrate
from certroa.certificates.flow import rigorous as rg
from certroa.certificates.flow.resimulate import resimulate
from certroa.certificates.flow.targets import EllipsoidTarget, NeuralTarget, targets_of


def test_inverse_of_orthogonal_factor_is_enclosed():
    """`Q^T` alone is not the inverse of a float Q; the enclosure contains the exact inverse (mpmath, 50 digits)."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 50
    rng = np.random.default_rng(0)
    Q = np.linalg.qr(rng.normal(size=(20, 5, 5)))[0]
    Q[3] += 1e-9 * rng.normal(size=(5, 5))          # a visibly non-orthogonal one too
    c, r, ok = rg.orthogonal_inverse(Q)
    assert ok.all()
    missed_by_transpose = 0
    for k in range(Q.shape[0]):
        inv = mpmath.matrix(Q[k].tolist()) ** -1
        exact = np.array([[float(inv[i, j]) for j in range(5)] for i in range(5)])
        err = np.array([[abs(inv[i, j] - mpmath.mpf(c[k, i, j])) for j in range(5)] for i in range(5)], dtype=float)
        assert np.all(err <= r[k])
        missed_by_transpose += int(np.any(exact != Q[k].T))
    assert missed_by_transpose > 0


def test_matmul_encloses_exact_products():
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40
    rng = np.random.default_rng(1)
    A, B = rng.normal(size=(3, 4, 4)), rng.normal(size=(3, 4, 4))
    c, r = rg.matmul(A, None, B, None)
    for k in range(3):
        exact = mpmath.matrix(A[k].tolist()) * mpmath.matrix(B[k].tolist())
        err = np.array([[abs(exact[i, j] - mpmath.mpf(c[k, i, j])) for j in range(4)] for i in range(4)], float)
        assert np.all(err <= r[k])


def test_ellipsoid_bound_is_rigorous_and_tight():
    """The entry test bounds x'Px over a rotated, stretched Lohner set from its structure (no 2^n vertices).  The
    test compares with the exact maximum, which for a convex form sits at one of the 2^n vertices: the set is
    declared inside {x'Px <= c} for c a little above that maximum and never for c below it."""
    import itertools

    rng = np.random.default_rng(2)
    n = 6
    L = rng.normal(size=(n, n))
    P = L @ L.T + n * np.eye(n)
    lo = rng.uniform(-0.2, 0.1, (50, n))
    S = LohnerSet.from_boxes(lo, lo + 0.02)
    S.C = np.linalg.qr(rng.normal(size=(50, n, n)))[0] * np.linspace(0.1, 2.0, n)
    corners = np.array(list(itertools.product((0, 1), repeat=n)), float)
    hull = S.hull()
    ratios = []
    for k in range(50):
        R = S.r0_lo[k] + corners * (S.r0_hi[k] - S.r0_lo[k])
        X = S.xhat[k] + R @ S.C[k].T
        vmax = np.einsum("mi,ij,mj->m", X, P, X).max()
        one, hk = S.take([k]), type(hull)(hull.lo[[k]], hull.hi[[k]])
        assert not EllipsoidTarget(P, vmax * (1 - 1e-9)).inside(one, hk)[0]
        lo_c, hi_c = vmax, 4 * vmax                   # smallest c proven inside, by bisection
        for _ in range(30):
            mid = 0.5 * (lo_c + hi_c)
            lo_c, hi_c = (lo_c, mid) if EllipsoidTarget(P, mid).inside(one, hk)[0] else (mid, hi_c)
        ratios.append(hi_c / vmax)
    assert np.median(ratios) < 1.3                   # first-order tight for these 0.02-wide sets


def test_neural_entry_needs_the_domain_box():
    """`{x in D : V <= c}`: a set with V <= c but outside D is not inside K."""
    system = certroa.load_case("case1")
    K = proven("case1", "neural_case1_R1")
    tgt = NeuralTarget(K)
    inside = LohnerSet.from_boxes(np.array([[0.0, 0.0]]), np.array([[0.02, 0.02]]))
    assert tgt.inside(inside, inside.hull())[0]
    shrunk = certroa.certificates.neural.region.NeuralSublevel(K.net, K.c, K.lo, np.array([0.01, 1.0]))
    assert not NeuralTarget(shrunk).inside(inside, inside.hull())[0]
    assert len(targets_of(K, system)) == 1


def test_one_time_per_box():
    """Each box has ONE entry time: the two halves of a box enter K at different times (each is a separately
    proven sub-box), while the whole box, whose enclosure never lies in K at one common time, is not proven."""
    system = certroa.load_case("case1")
    K = proven("case1", "neural_case1_R1")
    step = TaylorStep(TaylorTapes(system, 4))
    T = TargetSet(targets_of(K, system))
    lo = np.array([[0.5, -0.62], [0.6, -0.62], [0.5, -0.62]])
    hi = np.array([[0.6, -0.58], [0.7, -0.58], [0.7, -0.58]])
    out = integrate(step, T, lo, hi, FlowSettings(t_max=30.0).resolve(system))
    assert out.proven[0] and out.proven[1] and abs(out.t[0] - out.t[1]) > 0.5
    assert not out.proven[2]
    assert out.t.shape == (3,)


def test_per_box_results_do_not_depend_on_the_batch():
    system = certroa.load_case("case1")
    K = proven("case1", "neural_case1_R1")
    step = TaylorStep(TaylorTapes(system, 4))
    T = TargetSet(targets_of(K, system))
    s = FlowSettings(t_max=10.0).resolve(system)
    rng = np.random.default_rng(5)
    c = rng.uniform(-0.9, 0.9, (12, 2))
    together = integrate(step, T, c - 0.01, c + 0.01, s)
    for k in (0, 3):
        alone = integrate(step, T, c[[k]] - 0.01, c[[k]] + 0.01, s)
        assert alone.t[0] == together.t[k] and alone.reason[0] == together.reason[k]
        assert np.array_equal(alone.hull_lo[0], together.hull_lo[k])


def test_resimulate_reports_outcomes():
    system = certroa.load_case("case1")
    K = proven("case1", "neural_case1_R1")
    res = resimulate(system, np.array([[0.3, 0.2], [0.95, 0.95]]), K, horizon=200.0)
    assert list(res.verdict) == ["stable", "unstable"]
    assert res.entered_K[0] and res.summary()["states"] == 2


def _general_sets(n, m, rng, scale):
    """Lohner sets with every part non-zero: C r0, Q[r0, r0] / 2, B r and a ball W^-1 y."""
    xhat = rng.uniform(-0.3, 0.3, (m, n))
    S = LohnerSet.from_boxes(xhat - scale, xhat + scale)
    S.C = np.linalg.qr(rng.normal(size=(m, n, n)))[0] * 0.3
    S.Q = rng.normal(size=(m, n, n, n)) * 0.3 / scale           # Q[r0, r0] / 2 of the size of C r0
    S.B = np.linalg.qr(rng.normal(size=(m, n, n)))[0]
    S.r_lo, S.r_hi = -0.3 * scale * np.ones((m, n)), 0.3 * scale * np.ones((m, n))
    W = np.triu(rng.normal(size=(n, n))) + 2 * np.eye(n)
    S.rho, S.Wi = np.full(m, 2.0 * scale), np.linalg.inv(W)
    return S, W


def _points(S, W, k, rng):
    """k points of each set: r0, r in their boxes, y on the sphere of radius rho (the extreme ones)."""
    m, n = S.xhat.shape
    r0 = rng.uniform(S.r0_lo[:, None], S.r0_hi[:, None], (m, k, n))
    r = rng.uniform(S.r_lo[:, None], S.r_hi[:, None], (m, k, n))
    y = rng.normal(size=(m, k, n))
    y *= S.rho[:, None, None] / np.linalg.norm(y, axis=2, keepdims=True)
    q = 0.5 * np.einsum("mijl,mkj,mkl->mki", S.Q, r0, r0)
    return (S.xhat[:, None] + np.einsum("mij,mkj->mki", S.C, r0) + q + np.einsum("mij,mkj->mki", S.B, r)
            + y @ S.Wi.T)


@pytest.mark.parametrize("kind", ["ellipsoid", "linear", "hull"])
def test_entry_tests_account_for_every_part_of_the_set(kind):
    """Sets with every part non-zero (C r0, Q[r0, r0]/2, B r, the ball): sampled points lie in the hull; the
    ellipsoid test says no for c just below the largest sampled `x'Px`; the support `sup g . (x - z)` used by the
    neural entry test is above every sampled value (and mostly below the support of the hull)."""
    rng = np.random.default_rng(6)
    n, m = 4, 30
    S, W = _general_sets(n, m, rng, 0.01)
    X = _points(S, W, 400, rng)
    hull = S.hull()
    if kind == "hull":
        assert np.all((X >= hull.lo[:, None]) & (X <= hull.hi[:, None]))
    elif kind == "ellipsoid":
        P = np.diag([1.0, 2.0, 3.0, 4.0])
        top = np.einsum("mki,ij,mkj->mk", X, P, X).max(axis=1)
        for k in range(m):
            one, hk = S.take([k]), type(hull)(hull.lo[[k]], hull.hi[[k]])
            assert not EllipsoidTarget(P, top[k] * (1 - 1e-9)).inside(one, hk)[0]
    else:
        from certroa.certificates.flow.targets import _sup_linear

        g, z = rng.normal(size=(m, n)), rng.uniform(-0.3, 0.3, (m, n))
        sampled = np.einsum("mi,mki->mk", g, X - z[:, None]).max(axis=1)
        bound = _sup_linear(S, g, z)
        assert np.all(sampled <= bound)
        mid, rad = 0.5 * (hull.lo + hull.hi), 0.5 * (hull.hi - hull.lo)
        over_hull = np.einsum("mi,mi->m", g, mid - z) + np.einsum("mi,mi->m", np.abs(g), rad)
        assert np.mean(bound <= over_hull * (1 + 1e-9) + 1e-12) > 0.9   # and mostly tighter than the hull's


def test_spectral_norm_bound_is_rigorous_and_tight():
    """`|M|_2` of interval matrices (the ball part's gain) against mpmath's singular values at 40 digits."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40
    rng = np.random.default_rng(8)
    M = rng.normal(size=(12, 5, 5))
    M[:6] = np.linalg.qr(M[:6])[0] * (1 - 1e-3)                  # contractions close to rotations: g < 1 matters
    R = np.abs(rng.normal(size=M.shape)) * 1e-9
    bound = rg.spectral_norm_up(M, R)
    for k in range(M.shape[0]):
        exact = max(mpmath.svd_r(mpmath.matrix(M[k].tolist()), compute_uv=False))
        assert mpmath.mpf(float(bound[k])) >= exact + mpmath.mpf(float(np.sqrt(np.sum(R[k] ** 2)))) * 0.999
        assert bound[k] <= float(exact) * (1 + 1e-12) + 1e-8
    assert np.all(bound[:6] < 1.0)
