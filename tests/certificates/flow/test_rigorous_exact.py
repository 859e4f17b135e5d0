"""Exact references for the flow certificate's outward-rounded linear algebra (`rigorous.py`) and the Lohner set
(`lohner.py`): every float is a rational, so `fractions.Fraction` gives the exact value of each product and sum.

The cases are adversarial where the bound has no slack: interval matrices checked at the vertex that maximises
each entry's deviation (where `|C1| R2 + R1 (|C2| + R2)` is attained), sums of many terms whose float result
falls below the exact one (the relative inflation is then what covers it), tiny entries (the underflow term), and
boxes whose float midpoint is not their exact midpoint.  Issue #20: these kill the mutation gate's survivors in
`rigorous.py` and `lohner.py` (benchmarks/mutation/survivors.md).
"""

import itertools
from fractions import Fraction as F

import numpy as np
import pytest

from certroa.certificates.flow import LohnerSet
from certroa.certificates.flow import rigorous as rg
from certroa.systems.interval import Interval


def fr(a):
    """Object array of the exact rationals of a float array."""
    a = np.asarray(a, float)
    out = np.empty(a.shape, object)
    for idx in np.ndindex(a.shape):
        out[idx] = F(float(a[idx]))
    return out


def exact_matmul(A, B):
    return np.array([[sum((A[i, k] * B[k, j] for k in range(A.shape[1])), F(0)) for j in range(B.shape[1])]
                     for i in range(A.shape[0])], dtype=object)


def encloses(c, r, exact):
    """`|exact - c| <= r` entrywise, exactly."""
    return all(abs(e - F(float(cc))) <= F(float(rr))
               for e, cc, rr in zip(exact.ravel(), c.ravel(), r.ravel(), strict=True))


def ill_rounded(rng, shape):
    """Floats whose products and sums round (random mantissas, mixed signs, magnitudes over a few decades)."""
    return rng.normal(size=shape) * 10.0 ** rng.integers(-3, 3, shape)


def test_midrad_and_to_interval_enclose_exactly():
    rng = np.random.default_rng(0)
    lo = np.concatenate([ill_rounded(rng, 200), [1.0, -1e-300, 0.1]])
    hi = lo + np.abs(ill_rounded(rng, lo.shape)) * np.concatenate([np.ones(200), [2**-52, 3e-300, 1e-17]])
    c, r = rg.midrad(Interval(lo, hi))
    for a, b, cc, rr in zip(lo, hi, c, r, strict=True):
        assert F(cc) - F(rr) <= F(a) and F(b) <= F(cc) + F(rr)
    iv = rg.to_interval(c, r)
    for cc, rr, a, b in zip(c, r, iv.lo, iv.hi, strict=True):
        assert F(a) <= F(cc) - F(rr) and F(cc) + F(rr) <= F(b)
    assert np.sum(c - r != lo) > 0          # the float midpoint is not exact: the radius has to cover it


@pytest.mark.parametrize("which", ["both", "left", "right", "none"])
def test_matmul_of_interval_matrices_at_the_extreme_vertex(which):
    """Every entry's deviation `|X1 X2 - C1 C2|` is largest at the vertex with `sign(X1_ik - C1_ik) =
    sign(C1_ik) ...` aligned; the enclosure holds there, exactly, for each radius present."""
    rng = np.random.default_rng(1)
    p, k, q = 2, 3, 2
    C1, C2 = ill_rounded(rng, (p, k)), ill_rounded(rng, (k, q))
    R1 = np.abs(C1) * 0.7 if which in ("both", "left") else None
    R2 = np.abs(C2) * 1.3 if which in ("both", "right") else None
    c, r = rg.matmul(C1, R1, C2, R2)
    E1 = fr(C1), fr(C2)
    for i, j in itertools.product(range(p), range(q)):
        best = F(0)
        for s in itertools.product((-1, 1), repeat=2 * k):   # every vertex of row i of X1 and column j of X2
            x1 = [E1[0][i, m] + (s[m] * F(R1[i, m]) if R1 is not None else 0) for m in range(k)]
            x2 = [E1[1][m, j] + (s[k + m] * F(R2[m, j]) if R2 is not None else 0) for m in range(k)]
            best = max(best, abs(sum(a * b for a, b in zip(x1, x2, strict=True)) - F(c[i, j])))
        assert best <= F(r[i, j])
        if which != "none":
            assert best >= F(r[i, j]) * F(99, 100)          # ... and the radius is attained (tight)


def test_matmul_rounding_term_covers_long_float_sums():
    """Point matrices (no radii): the float product errs by up to gamma_k |C1| |C2|; long cancelling sums make
    that error visible, and the radius covers it."""
    rng = np.random.default_rng(2)
    k = 64
    A = ill_rounded(rng, (3, 4, k))
    B = ill_rounded(rng, (3, k, 2))
    c, r = rg.matmul(A, None, B, None)
    missed_by_float = 0
    for m in range(3):
        exact = exact_matmul(fr(A[m]), fr(B[m]))
        assert encloses(c[m], r[m], exact)
        missed_by_float += sum(e != F(cc) for e, cc in zip(exact.ravel(), c[m].ravel(), strict=True))
    assert missed_by_float > 0


def test_matmul_underflow_term():
    """Products of subnormal size: the relative terms vanish, the `k TINY` term must cover the rounding."""
    A = np.array([[[3e-200, -7e-201]]])
    B = np.array([[[5e-170], [9e-171]]])
    c, r = rg.matmul(A, None, B, None)
    exact = exact_matmul(fr(A[0]), fr(B[0]))
    assert encloses(c[0], r[0], exact) and c[0, 0, 0] != exact[0, 0]


def test_matvec_with_interval_vector():
    rng = np.random.default_rng(3)
    C = ill_rounded(rng, (5, 3, 4))
    v = ill_rounded(rng, (5, 4))
    rv = np.abs(v) * 0.5
    c, r = rg.matvec(C, np.abs(C) * 0.2, v, rv)
    assert c.shape == (5, 3) and r.shape == (5, 3)
    for m in range(5):
        for i in range(3):
            # the vertex aligned with every term: |X v - c| is largest there
            s = np.sign(C[m, i] * v[m])
            x = [F(C[m, i, j]) + s[j] * F(0.2 * abs(C[m, i, j])) for j in range(4)]
            y = [F(v[m, j]) + np.sign(v[m, j]) * F(rv[m, j]) for j in range(4)]
            val = sum(a * b for a, b in zip(x, y, strict=True))
            assert abs(val - F(c[m, i])) <= F(r[m, i])
    c0, r0 = rg.matvec(C, None, v, None)                 # point matrix and vector: the rounding term alone
    for m in range(5):
        exact = exact_matmul(fr(C[m]), fr(v[m][:, None]))[:, 0]
        assert encloses(c0[m], r0[m], exact)


def test_upper_bounds_of_non_negative_sums_exactly():
    """`absmatvec_up`, `norm2_up`, `form_up`: float sums of non-negative terms may fall below the exact sum; the
    bounds never do (many terms, so that the float sum is below it in many entries)."""
    rng = np.random.default_rng(4)
    m, n = 40, 9
    A = ill_rounded(rng, (m, n, n))
    u = np.abs(ill_rounded(rng, (m, n)))
    up = rg.absmatvec_up(A, u)
    below = 0
    for a in range(m):
        exact = [sum((abs(F(A[a, i, j])) * F(u[a, j]) for j in range(n)), F(0)) for i in range(n)]
        assert all(e <= F(b) for e, b in zip(exact, up[a], strict=True))
        below += sum(F(x) < e for x, e in zip(np.abs(A[a]) @ u[a], exact, strict=True))
    assert below > 0
    nrm = rg.norm2_up(A.reshape(m, -1))
    for a in range(m):
        assert sum(F(x) ** 2 for x in A[a].ravel()) <= F(nrm[a]) ** 2
    T = np.abs(ill_rounded(rng, (m, 2, n, n)))
    v = np.abs(ill_rounded(rng, (m, n)))
    fu = rg.form_up(T, u, v)
    for a in range(m):
        for i in range(2):
            exact = sum((F(T[a, i, j, k]) * F(u[a, j]) * F(v[a, k]) for j in range(n) for k in range(n)), F(0))
            assert exact <= F(fu[a, i])


def test_norm2_up_is_tight_and_covers_small_vectors():
    v = np.array([[3.0, 4.0], [1e-150, 1e-150], [0.0, 0.0]])
    b = rg.norm2_up(v)
    assert 5.0 <= b[0] <= 5.0 * (1 + 1e-14)
    assert F(b[1]) ** 2 >= 2 * F(1e-150) ** 2 and b[2] >= 0.0


def test_norm2_up_below_the_square_underflow():
    # squares of |v| below ~1e-154 underflow in float; the row is scaled by a power of two first
    b = rg.norm2_up(np.array([[1e-200, 1e-200], [3e-310, 0.0], [1e-200, 1.0], [0.0, 0.0]]))
    assert F(b[0]) ** 2 >= 2 * F(1e-200) ** 2 and F(b[1]) >= F(3e-310) and F(b[2]) ** 2 >= F(1.0) + F(1e-200) ** 2
    assert b[0] < 1.5e-200 and b[3] > 0.0  # still tight, and never 0


def test_quadratic_form_over_a_box_exactly():
    """`Q[x, x] / 2` over `c +- r` at the box's vertices and random points, exact rationals."""
    rng = np.random.default_rng(5)
    m, k, n = 6, 2, 3
    Q = ill_rounded(rng, (m, k, n, n))
    c = ill_rounded(rng, (m, n)) * 0.1
    r = np.abs(ill_rounded(rng, (m, n))) * 0.1
    qc, qr = rg.quadratic(Q, c, r)
    for a in range(m):
        pts = [np.array(s) for s in itertools.product((-1, 1), repeat=n)]
        pts += [rng.uniform(-1, 1, n) for _ in range(20)]
        for s in pts:
            x = [F(c[a, j]) + F(float(s[j])) * F(r[a, j]) for j in range(n)]
            for i in range(k):
                val = sum(F(Q[a, i, j, l]) * x[j] * x[l] for j in range(n) for l in range(n)) / 2
                assert abs(val - F(qc[a, i])) <= F(qr[a, i])
    # a point box (r = 0): only the rounding of the float form remains, and it is covered
    qc0, qr0 = rg.quadratic(Q, c, np.zeros_like(c))
    for a in range(m):
        for i in range(k):
            val = sum(F(Q[a, i, j, l]) * F(c[a, j]) * F(c[a, l]) for j in range(n) for l in range(n)) / 2
            assert abs(val - F(qc0[a, i])) <= F(qr0[a, i])


def test_add_encloses_the_sum_of_midpoint_radius_quantities():
    rng = np.random.default_rng(6)
    c1, c2 = ill_rounded(rng, 300), ill_rounded(rng, 300)
    r1, r2 = np.abs(ill_rounded(rng, 300)) * 1e-3, np.zeros(300)
    c, r = rg.add(c1, r1, c2, r2)
    for a, ra, b, cc, rr in zip(c1, r1, c2, c, r, strict=True):
        for s in (-1, 1):
            assert abs(F(a) + s * F(ra) + F(b) - F(cc)) <= F(rr)
    c, r = rg.add(c1, np.zeros(300), c2, np.zeros(300))     # point sums: the rounding of c alone
    assert all(abs(F(a) + F(b) - F(cc)) <= F(rr) for a, b, cc, rr in zip(c1, c2, c, r, strict=True))
    assert any(F(a) + F(b) != F(cc) for a, b, cc in zip(c1, c2, c, strict=True))


def _exact_inverse(B):
    """Gauss-Jordan in rationals."""
    n = B.shape[0]
    M = [[F(float(B[i, j])) for j in range(n)] + [F(int(i == j)) for j in range(n)] for i in range(n)]
    for col in range(n):
        piv = next(i for i in range(col, n) if M[i][col] != 0)
        M[col], M[piv] = M[piv], M[col]
        p = M[col][col]
        M[col] = [x / p for x in M[col]]
        for i in range(n):
            if i != col and M[i][col] != 0:
                f = M[i][col]
                M[i] = [x - f * y for x, y in zip(M[i], M[col], strict=True)]
    return np.array([row[n:] for row in M], dtype=object)


def test_inverse_enclosure_of_a_general_matrix_exactly():
    """A non-orthogonal B with a float approximate inverse M: `M +- r` holds the exact inverse; an approximate
    inverse that is far off is refused (`ok` False)."""
    rng = np.random.default_rng(7)
    B = rng.normal(size=(8, 3, 3)) + 2 * np.eye(3)
    M = np.linalg.inv(B)
    M[2] *= 1 + 1e-6                       # a poorer approximate inverse: the radius must grow to cover it
    c, r, ok = rg.inverse_enclosure(B, M)
    assert ok.all()
    for k in range(8):
        assert encloses(c[k], r[k], _exact_inverse(B[k]))
    assert r[2].max() > 1e-7 > r[0].max()
    _, _, ok = rg.inverse_enclosure(B, M * 1.8)
    assert not ok.any()


def test_lohner_set_from_boxes_holds_its_boxes_exactly():
    rng = np.random.default_rng(8)
    lo = ill_rounded(rng, (50, 3))
    hi = lo + np.abs(ill_rounded(rng, (50, 3))) * 1e-3
    S = LohnerSet.from_boxes(lo, hi)
    assert S.m == 50 and S.n == 3 and np.all(S.r_lo == 0) and np.all(S.r_hi == 0)
    for idx in np.ndindex(lo.shape):
        assert F(S.xhat[idx]) + F(S.r0_lo[idx]) <= F(lo[idx])
        assert F(S.xhat[idx]) + F(S.r0_hi[idx]) >= F(hi[idx])
    H = S.hull()
    assert np.all(H.lo <= lo) and np.all(H.hi >= hi)
    assert np.all(H.hi - H.lo <= hi - lo + 64 * np.spacing(np.maximum(abs(lo), abs(hi))))   # no wider than rounding


def _general(rng, m=20, n=3, scale=0.01):
    xhat = rng.uniform(-0.3, 0.3, (m, n))
    S = LohnerSet.from_boxes(xhat - scale, xhat + scale)
    S.C = rng.normal(size=(m, n, n)) * 0.5
    S.Q = rng.normal(size=(m, n, n, n)) * 5.0
    S.B = rng.normal(size=(m, n, n))
    S.r_lo, S.r_hi = -scale * rng.uniform(0.1, 1, (m, n)), scale * rng.uniform(0.1, 1, (m, n))
    W = np.triu(rng.normal(size=(n, n))) + 2 * np.eye(n)
    S.rho, S.Wi = rng.uniform(0.5, 2.0, m) * scale, np.linalg.inv(W)
    return S


def _extreme_points(S, R, rng, k=300):
    """Points of the set pushed to the vertices of r0 and r and the sphere of the ball, mapped by R."""
    m, n = S.xhat.shape
    r0 = np.where(rng.random((m, k, n)) < 0.5, S.r0_lo[:, None], S.r0_hi[:, None])
    r = np.where(rng.random((m, k, n)) < 0.5, S.r_lo[:, None], S.r_hi[:, None])
    y = rng.normal(size=(m, k, n))
    y *= S.rho[:, None, None] / np.linalg.norm(y, axis=2, keepdims=True)
    d = (np.einsum("mij,mkj->mki", S.C, r0) + 0.5 * np.einsum("mijl,mkj,mkl->mki", S.Q, r0, r0)
         + np.einsum("mij,mkj->mki", S.B, r) + y @ S.Wi.T)
    return d if R is None else d @ R.T


@pytest.mark.parametrize("with_R", [False, True])
def test_lohner_image_and_ball_box_hold_every_part(with_R):
    """`image(R)` encloses `R (C r0 + Q[r0, r0] / 2 + B r + W^-1 y)` at the extreme points of each part, for
    R = identity (None) and a general R; `ball_box` bounds the ball part alone, and each part counts."""
    rng = np.random.default_rng(9)
    S = _general(rng)
    R = rng.normal(size=(2, 3)) if with_R else None
    c, r = S.image(R)
    D = _extreme_points(S, R, rng)
    assert np.all(np.abs(D - c[:, None]) <= r[:, None] * (1 - 1e-12))       # the float test, with room to spare
    # each part matters: dropping one lets a sampled point out somewhere
    for part in ("Q", "rho", "B", "C"):
        T = S.take(np.arange(S.m))
        if part == "Q":
            T.Q = None
        elif part == "rho":
            T.rho = None
        elif part == "B":
            T.r_lo, T.r_hi = np.zeros_like(T.r_lo), np.zeros_like(T.r_hi)
        else:
            T.r0_lo, T.r0_hi = np.zeros_like(T.r0_lo), np.zeros_like(T.r0_hi)
        tc, tr = T.image(R)
        assert np.any(np.abs(D - tc[:, None]) > tr[:, None]), part
    y = rng.normal(size=(S.m, 500, 3))
    y *= S.rho[:, None, None] / np.linalg.norm(y, axis=2, keepdims=True)
    e = y @ S.Wi.T if R is None else y @ S.Wi.T @ R.T
    bb = S.ball_box(R)
    assert np.all(np.abs(e) <= bb[:, None]) and np.all(bb <= np.abs(e).max(axis=1) * 1.05 + 1e-15)


def test_lohner_hull_holds_the_set():
    rng = np.random.default_rng(10)
    S = _general(rng)
    X = S.xhat[:, None] + _extreme_points(S, None, rng)
    H = S.hull()
    assert np.all((X >= H.lo[:, None]) & (X <= H.hi[:, None]))


def test_lohner_take_and_put_carry_every_part():
    rng = np.random.default_rng(11)
    S = _general(rng, m=6)
    plain = LohnerSet.from_boxes(S.xhat - 1, S.xhat + 1)          # no Q, no ball yet
    idx = np.array([1, 4])
    part = S.take(idx)
    plain.put(idx, part)
    for name in ("xhat", "C", "r0_lo", "r0_hi", "B", "r_lo", "r_hi", "Q"):
        assert np.array_equal(getattr(plain, name)[idx], getattr(S, name)[idx]), name
    assert np.array_equal(plain.rho[idx], S.rho[idx]) and plain.rho[0] == 0.0 and plain.Wi is S.Wi
    assert np.all(plain.Q[0] == 0.0)
    c_all, r_all = plain.image()
    one = plain.take([4])
    c1, r1 = one.image()
    assert np.array_equal(c_all[4], c1[0]) and np.array_equal(r_all[4], r1[0])


def test_exact_zero_results_get_a_non_negative_radius():
    """Where the float result is exact (a zero sum, zero operands), only the absolute `TINY` term is left: every
    radius and upper bound stays >= 0 (a negative radius holds no value, not even the exact one)."""
    z = np.zeros((1, 2, 2))
    assert np.all(rg.matmul(z, None, z, None)[1] >= 0) and np.all(rg.matmul(z, z, z, z)[1] >= 0)
    c, r = rg.add(np.array([1.0, 0.0]), np.zeros(2), np.array([-1.0, 0.0]), np.zeros(2))
    assert np.all(c == 0) and np.all(r >= 0)
    assert rg.norm2_up(np.zeros((1, 3)))[0] >= 0 and np.all(rg.absmatvec_up(z, np.zeros((1, 2))) >= 0)
    assert np.all(rg.form_up(np.zeros((1, 1, 2, 2)), np.zeros((1, 2)), np.zeros((1, 2))) >= 0)
    qc, qr = rg.quadratic(np.zeros((1, 1, 2, 2)), np.zeros((1, 2)), np.zeros((1, 2)))
    assert qc[0, 0] == 0 and qr[0, 0] >= 0
    c, r, ok = rg.inverse_enclosure(np.eye(2)[None], np.eye(2)[None])
    assert ok.all() and np.all(r >= 0) and np.array_equal(c[0], np.eye(2))
    assert rg.spectral_norm_up(np.zeros((1, 2, 2)), None)[0] >= 0


def test_inverse_enclosure_is_attained():
    """`M = H` (Hadamard, exact), `B = H^-1 (I - d J)` (J all ones, d = 2^-20: every float exact): then
    `E = M B - I = -d J` exactly, `B^-1 - M = F M` with `F = d / (1 - 2 d) J`, so column 0 of `B^-1 - M` equals
    `eps max_k |M_k0|` with `eps = ||E|| / (1 - ||E||)`: the bound is attained and may not shrink by any term."""
    d = 2.0**-20
    H = np.array([[1.0, 1.0], [1.0, -1.0]])
    B = (0.5 * H) @ (np.eye(2) - d * np.ones((2, 2)))
    c, r, ok = rg.inverse_enclosure(B[None], H[None])
    assert ok.all()
    exact = _exact_inverse(B)
    dev = [abs(exact[i, 0] - F(H[i, 0])) for i in range(2)]
    assert dev[0] == dev[1] == 2 * F(d) / (1 - 2 * F(d))        # (F M)_i0 = ||F||_inf max_k |M_k0|
    assert all(v <= F(r[0, i, 0]) for i, v in enumerate(dev))
    assert r[0, 0, 0] <= float(dev[0]) * (1 + 1e-8)             # attained, up to the rounding steps


def test_spectral_norm_of_point_matrices_exactly():
    """Point matrices (no radius): only the eigen-residual term covers the float eigenvalue; mpmath at 40 digits,
    including near-rotations and rank-one matrices."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40
    rng = np.random.default_rng(12)
    M = rng.normal(size=(40, 4, 4))
    M[:10] = np.linalg.qr(M[:10])[0]
    M[10:15] = rng.normal(size=(5, 4, 1)) * rng.normal(size=(5, 1, 4))
    big = rng.normal(size=(6, 16, 16)) * 10.0 ** rng.integers(-2, 3, (6, 16, 16))   # long sums: a larger residual
    for A in (M, big):
        bound = rg.spectral_norm_up(A, None)
        for k in range(A.shape[0]):
            exact = max(mpmath.svd_r(mpmath.matrix(A[k].tolist()), compute_uv=False))
            assert mpmath.mpf(float(bound[k])) >= exact
            assert bound[k] <= float(exact) * (1 + 1e-12)


def test_spectral_norm_without_a_near_orthogonal_basis_gives_no_bound(monkeypatch):
    """If the eigenvectors were far from orthogonal (`||V^T V - I|| >= 1/2`, never seen from `eigh`), the
    Bauer-Fike bound does not apply: the answer is infinite, never a finite guess."""
    real = np.linalg.eigh

    M = np.random.default_rng(13).normal(size=(3, 3, 3))
    good = rg.spectral_norm_up(M, None)
    for skew in (1.2, 1.6):             # ||V^T V - I||_F = 0.76 (a finite but invalid scale) and 2.7
        monkeypatch.setattr(rg.np.linalg, "eigh", lambda S, skew=skew: (real(S)[0], real(S)[1] * skew))
        assert np.all(np.isinf(rg.spectral_norm_up(M, None))) and np.all(np.isfinite(good))


def test_inverse_enclosure_uses_the_row_sum_norm():
    """`E = M B - I` with one non-zero row (`-d, -d`): `||E||_inf = 2 d` but its column sums are d; the deviation
    `(F M)_0j = 2 d / (1 - d)` needs the row-sum norm (a column-sum norm would bound it by about d)."""
    d = 2.0**-20
    H = np.array([[1.0, 1.0], [1.0, -1.0]])
    E = np.array([[-d, -d], [0.0, 0.0]])
    B = (0.5 * H) @ (np.eye(2) + E)
    c, r, ok = rg.inverse_enclosure(B[None], H[None])
    exact = _exact_inverse(B)
    assert ok.all() and abs(exact[0, 0] - F(H[0, 0])) == 2 * F(d) / (1 - F(d))
    assert encloses(c[0], r[0], exact)


def test_lohner_parts_that_are_absent_are_zero():
    """A set without a ball part or a quadratic part: `ball_box` is zero of the right shape (identity or R),
    `q_midrad` is zero, and the image is that of `C r0 + B r` alone."""
    rng = np.random.default_rng(14)
    S = LohnerSet.from_boxes(rng.uniform(-1, 0, (4, 3)), rng.uniform(0, 1, (4, 3)))
    R = rng.normal(size=(2, 3))
    assert np.array_equal(S.ball_box(), np.zeros((4, 3))) and np.array_equal(S.ball_box(R), np.zeros((4, 2)))
    qc, qr = S.q_midrad()
    assert np.array_equal(qc, np.zeros((4, 3))) and np.array_equal(qr, np.zeros((4, 3)))
    c, r = S.image(R)
    assert c.shape == (4, 2) and np.all(r > 0)


def test_lohner_image_takes_a_matrix_per_set_and_follows_a_new_q():
    """`R` `(m, k, n)` (one per set) gives the image of `R` `(k, n)` broadcast; the cached `Q[r0, r0] / 2`
    enclosure is recomputed when Q is replaced."""
    rng = np.random.default_rng(15)
    S = _general(rng, m=5)
    R = rng.normal(size=(2, 3))
    c2, r2 = S.image(R)
    c3, r3 = S.image(np.broadcast_to(R, (5, 2, 3)).copy())
    assert np.array_equal(c2, c3) and np.array_equal(r2, r3)
    assert np.array_equal(S.ball_box(R), S.ball_box(np.broadcast_to(R, (5, 2, 3)).copy()))
    before = S.image()
    S.Q = S.Q * 3.0                                      # a new array: the cache must not answer for it
    fresh = LohnerSet(S.xhat, S.C, S.r0_lo, S.r0_hi, S.B, S.r_lo, S.r_hi, S.Q, S.rho, S.Wi)
    after = S.image()
    assert np.array_equal(after[0], fresh.image()[0]) and np.array_equal(after[1], fresh.image()[1])
    assert not np.array_equal(after[1], before[1])
