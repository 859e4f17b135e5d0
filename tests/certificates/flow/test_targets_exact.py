"""Entry tests into K (`targets.py`) against exact references, at the inputs where their bounds have no slack.

* Ellipsoid: ill-conditioned P (eigenvalues 1e-6 ... 1e2), points along the direction where `P - R^T R` (R the
  float Cholesky factor) is largest relative to P: there the float form `|R x|^2` falls below the exact `x'Px` by
  more than the rounding factor covers, so only the `eps |x|^2` term keeps the test sound.  The set must be refused
  for the largest float c below the exact `x'Px` (`fractions`) and accepted just above it, with and without a
  centre, several sets per call.
* Neural sublevel set: thin rotated parallelograms around the level set of a stored Case I network: a set whose
  sampled V exceeds c is refused, most sets well inside are accepted, thin sets beyond their box hull's bound too.
* `targets_of`: each region type gives its entry test with the region's own parameters, through the trust check.
Issue #20: kills the mutation gate's survivors in `targets.py`.
"""

from fractions import Fraction as F

import casadi as ca
import numpy as np
import pytest

import certroa
from certroa.certificates import sep_neighbourhood
from certroa.certificates.flow import LohnerSet
from certroa.certificates.flow import targets as tg
from certroa.certificates.neural.candidate import NeuralCandidate
from certroa.certificates.neural.region import NeuralSublevel
from certroa.errors import ConfigError, VerificationError
from certroa.regions import Ball, Box, QuadraticSublevel, Union
from certroa.systems import generic
from certroa.systems.interval import Interval


def exact_form(P, x, z=None):
    """`(x - z)' P (x - z)` exactly, for float arrays x, z (None: 0) and P."""
    n = len(x)
    d = [F(float(x[i])) - (F(0) if z is None else F(float(z[i]))) for i in range(n)]
    return sum((d[i] * F(float(P[i, j])) * d[j] for i in range(n) for j in range(n)), F(0))


def below(x: F) -> float:
    """The largest float < x."""
    c = float(x)
    while F(c) >= x:
        c = float(np.nextafter(c, -np.inf))
    return c


def worst_direction(P, R):
    """Unit direction maximising `d'(P - R^T R)d / d'Pd` (P - R^T R exact, then rounded to float)."""
    n = P.shape[0]
    E = np.array([[float(F(float(P[i, j])) - sum((F(float(R[k, i])) * F(float(R[k, j])) for k in range(n)), F(0)))
                   for j in range(n)] for i in range(n)])
    w, V = np.linalg.eig(np.linalg.solve(P, E))
    d = V[:, np.argmax(w.real)].real
    return d / np.linalg.norm(d)


def test_ellipsoid_eps_bounds_the_exact_cholesky_residual():
    """`eps >= ||P - R^T R||_2` exactly (R the float Cholesky factor; 50-digit eigenvalues of the exact residual)."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 50
    rng = np.random.default_rng(0)
    for _ in range(60):
        n = int(rng.integers(1, 4))
        Qm = np.linalg.qr(rng.normal(size=(n, n)))[0]
        P = Qm @ np.diag(10.0 ** rng.uniform(-3, 2, n)) @ Qm.T
        P = 0.5 * (P + P.T)
        t = tg.EllipsoidTarget(P, 1.0)
        E = mpmath.matrix(n, n)
        for i in range(n):
            for j in range(n):
                E[i, j] = mpmath.mpf(float(P[i, j])) - mpmath.fsum(mpmath.mpf(float(t.R[k, i])) *
                                                                  mpmath.mpf(float(t.R[k, j])) for k in range(n))
        spectral = max(abs(v) for v in mpmath.eigsy(E)[0])
        assert mpmath.mpf(t.eps) >= spectral, (P, t.eps, spectral)


@pytest.mark.parametrize("centred", [False, True])
def test_ellipsoid_entry_is_exact_for_ill_conditioned_forms(centred):
    rng = np.random.default_rng(3)
    n, refused_without_eps = 3, 0
    for _ in range(12):
        Qm = np.linalg.qr(rng.normal(size=(n, n)))[0]
        P = Qm @ np.diag(10.0 ** rng.uniform(-6, 2, n)) @ Qm.T
        P = 0.5 * (P + P.T)
        d = worst_direction(P, tg.EllipsoidTarget(P, 1.0).R)
        z = -3.5 * d if centred else None         # the long point z + 7 d has x + z = 0: `|x - z|` must be used
        # two points along it, one short (|x| < 1) and one long (|x| > 2), and a far decoy: one set each
        pts = np.array([0.3 * d, 7.0 * d, 40.0 * d]) + (0 if z is None else z)
        S = LohnerSet.from_boxes(pts, pts)
        hull = S.hull()
        for k in range(2):
            exact = exact_form(P, pts[k], z)
            for c, want in ((below(exact), False), (float(exact) * (1 + 1e-9), True)):
                got = tg.EllipsoidTarget(P, c, centre=z).inside(S, hull)
                assert got[k] == want and not got[2], (k, c, float(exact), got)
            t = tg.EllipsoidTarget(P, below(exact), centre=z)
            t.eps = 0.0
            refused_without_eps += not t.inside(S, hull)[k]
    assert refused_without_eps < 24            # the eps term is what refuses some of them (the test has teeth)


def parallelograms(centres, a, b, angles):
    """Lohner sets `xhat + C r0`, `C = rot(angle) diag(a, b)`, `r0 in [-1, 1]^2`, one per centre."""
    S = LohnerSet.from_boxes(centres - 1.0, centres + 1.0)
    S.xhat = centres.copy()
    S.r0_lo, S.r0_hi = -np.ones_like(centres), np.ones_like(centres)
    c, s = np.cos(angles), np.sin(angles)
    S.C = np.stack([np.stack([c * a, -s * b], -1), np.stack([s * a, c * b], -1)], -2)
    return S


def test_neural_entry_refuses_every_set_with_a_sampled_value_above_c():
    r = certroa.load_region("tests/data/neural_case1_R1.npz")
    cand = NeuralCandidate(r.net)
    rng = np.random.default_rng(5)
    m = 300
    centres = rng.uniform(-0.9, 0.9, (m, 2))
    S = parallelograms(centres, 0.04, 0.002, rng.uniform(0, np.pi, m))
    r0 = np.concatenate([np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]], float), rng.uniform(-1, 1, (60, 2))])
    X = S.xhat[:, None] + np.einsum("mij,kj->mki", S.C, r0)
    vmax = cand.value(X.reshape(-1, 2)).reshape(m, -1).max(axis=1)
    K = NeuralSublevel(r.net, r.c, r.lo, r.hi)
    got = tg.NeuralTarget(K).inside(S, S.hull())
    straddle = vmax > r.c
    assert straddle.sum() > 20 and not got[straddle].any()           # sound: sets with V > c somewhere refused
    well = vmax < r.c - 0.05
    assert well.sum() > 50 and got[well].mean() > 0.9                # and tight enough to accept most inside
    # a thin rotated set is judged by its own extent along grad V: some are accepted whose box hull is not
    H = S.hull()
    boxes = LohnerSet.from_boxes(H.lo, H.hi)
    as_box = tg.NeuralTarget(K).inside(boxes, boxes.hull())
    assert np.all(as_box <= got) and np.sum(got & ~as_box) >= 3
    # the same sets, each with c just below its own sampled maximum: all refused (one target per level)
    for k in np.flatnonzero(well)[:10]:
        Kk = NeuralSublevel(r.net, float(vmax[k]) * (1 - 1e-9), r.lo, r.hi)
        assert not tg.NeuralTarget(Kk).inside(S.take([k]), S.take([k]).hull())[0]


def _recording_trust(monkeypatch):
    seen = []
    monkeypatch.setattr(tg, "require_verified", lambda region, system: seen.append((region, system)) or region)
    return seen


def test_targets_of_maps_each_region_type_to_its_entry_test(monkeypatch):
    seen = _recording_trust(monkeypatch)
    system = object()
    P = np.array([[2.0, 0.5], [0.5, 1.0]])
    (q,) = tg.targets_of(QuadraticSublevel(P, 0.3, name="quad"), system)
    assert isinstance(q, tg.EllipsoidTarget) and q.c == 0.3 and q.name == "quad" and np.allclose(q.R.T @ q.R, P)
    assert np.array_equal(q.z, np.zeros(2))
    (b,) = tg.targets_of(Ball(0.5, 2, center=[0.25, -1.0], name="ball"), system)
    assert isinstance(b, tg.EllipsoidTarget) and b.c == 0.25 and b.name == "ball"
    assert np.array_equal(b.z, [0.25, -1.0]) and np.array_equal(b.R, np.eye(2))
    (x,) = tg.targets_of(Box([-1.0, -2.0], [1.0, 0.5], name="box"), system)
    assert isinstance(x, tg.BoxTarget) and x.name == "box"
    assert np.array_equal(x.index.lo, [[-1.0, -2.0]]) and np.array_equal(x.index.hi, [[1.0, 0.5]])
    r = certroa.load_region("tests/data/neural_case1_R1.npz")
    (nt,) = tg.targets_of(NeuralSublevel(r.net, r.c, r.lo, r.hi, name="nn"), system)
    assert isinstance(nt, tg.NeuralTarget) and nt.name == "nn" and nt.c == r.c
    assert np.array_equal(nt.lo, r.lo) and np.array_equal(nt.hi, r.hi)
    members = [Ball(0.5, 2, name="m0"), Box([0.0, 0.0], [1.0, 1.0], name="m1")]
    u = tg.targets_of(Union(members, name="u"), system)
    assert [t.name for t in u] == ["m0", "m1"]
    assert all(s is system for _, s in seen) and [reg.name for reg, _ in seen[-3:]] == ["u", "m0", "m1"]

    class Chained:
        def flow_targets(self, sys):
            return ["own", sys]

    assert tg.targets_of(Chained(), system) == ["own", system]
    with pytest.raises(ConfigError, match="no entry test for region type object; use a quadratic, ball, box, neural, "
                                          "union or flow region as K"):
        tg.targets_of(object(), system)


def test_targets_of_checks_the_record_against_the_given_system():
    a = generic(lambda x: ca.vertcat(x[1], -x[0] - x[1] - x[0] ** 3), 2, name="a")
    b = generic(lambda x: ca.vertcat(x[1], -x[0] - 0.5 * x[1] - x[0] ** 3), 2, name="b")
    K = sep_neighbourhood(a)
    assert len(tg.targets_of(K, a)) == 1
    with pytest.raises(VerificationError, match="flow target K 'sep_neighbourhood' cannot be trusted: the sep_"):
        tg.targets_of(K, b)
    with pytest.raises(VerificationError):
        tg.targets_of(Union([K], name="u", kind="verified", status="verified", proof=K.proof), b)


def test_target_set_gives_each_set_its_first_target_and_box_targets_need_the_whole_hull():
    lo = np.array([[0.0, 0.0], [0.5, 0.5], [2.0, 2.0], [-0.1, 0.2], [0.7, 0.7]])
    S = LohnerSet.from_boxes(lo, lo + 0.2)
    hull = S.hull()
    boxes = tg.BoxTarget(np.array([[-1.0, -1.0], [0.6, 0.6]]), np.array([[0.6, 0.6], [1.0, 1.0]]), name="tiles")
    assert boxes.name == "tiles"
    # set 0 in tile 0, set 1 straddles both tiles (in neither), set 4 in tile 1, set 2 in none, set 3 in tile 0
    assert boxes.inside(S, hull).tolist() == [True, False, False, True, True]
    ball = tg.EllipsoidTarget(np.eye(2), 1.0, name="ball")   # the unit disk holds sets 0, 1 and 3
    ts = tg.TargetSet([ball, boxes])
    assert ts.names == ["ball", "tiles"]
    assert ts.first(S, hull).tolist() == [0, 0, -1, 0, 1]
    assert tg.TargetSet([boxes, ball]).first(S, hull).tolist() == [0, 1, -1, 0, 0]
    assert tg.TargetSet([]).first(S, hull).tolist() == [-1] * 5
    # the last set left is still tried against the later targets; all found early: the rest are skipped
    assert ts.first(S.take([0, 4]), Interval(hull.lo[[0, 4]], hull.hi[[0, 4]])).tolist() == [0, 1]
    assert ts.first(S.take([0, 1, 3]), Interval(hull.lo[[0, 1, 3]], hull.hi[[0, 1, 3]])).tolist() == [0, 0, 0]


@pytest.mark.parametrize("centred", [False, True])
def test_ellipsoid_centre_refusal_refuses_only_sets_the_bound_refuses(centred):
    """`EllipsoidTarget.inside` first refuses the sets whose point xhat is proven outside K (`centre_outside`),
    then applies `bound`: the verdicts are those of `bound <= c` alone, on sets around the boundary of
    ill-conditioned ellipsoids, with a quadratic term, and with error boxes r that leave out 0 (xhat is then no
    point of the set: here xhat lies outside K while the whole set lies inside, and only `bound` may judge)."""
    rng = np.random.default_rng(11)
    n, m = 3, 400
    refused_early = accepted = 0
    for _ in range(6):
        Qm = np.linalg.qr(rng.normal(size=(n, n)))[0]
        P = Qm @ np.diag(10.0 ** rng.uniform(-3, 1, n)) @ Qm.T
        z = rng.normal(size=n) if centred else None
        t = tg.EllipsoidTarget(P, 1.0, centre=z)
        u = rng.normal(size=(m, n))
        u /= np.sqrt(np.einsum("mi,ij,mj->m", u, t.P, u))[:, None]         # on the boundary x'Px = 1
        x = u * rng.uniform(0.2, 1.6, (m, 1)) + (0.0 if z is None else z)
        S = LohnerSet.from_boxes(x - 1e-4, x + 1e-4)
        S.C = S.C * rng.uniform(0.5, 20.0, (m, 1, 1))
        S.Q = rng.normal(size=(m, n, n, n)) * 10.0
        S.r_lo, S.r_hi = -rng.uniform(0, 1e-5, (m, n)), rng.uniform(0, 1e-5, (m, n))
        # a third of the sets: xhat pushed outward, the error box r pulling the set back inside
        off = np.arange(m) % 3 == 0
        push = u[off] * 0.05
        S.xhat[off] += push
        S.r_lo[off], S.r_hi[off] = -push * 1.0001, -push * 0.9999
        hull = S.hull()
        got = t.inside(S, hull)
        want = t.bound(S, hull) <= t.c
        early = t.centre_outside(S)
        assert np.array_equal(got, want)
        assert not np.any(early & want) and not np.any(early[off])       # refuses only what bound refuses
        refused_early += int(early.sum())
        accepted += int(want.sum())
        assert np.any(want[off])                                       # xhat outside K, the set inside: accepted
    assert refused_early > 0.2 * 6 * m and accepted > 0.1 * 6 * m      # both branches are exercised


def above(x: F) -> float:
    """The smallest float >= x."""
    c = float(x)
    while F(c) < x:
        c = float(np.nextafter(c, np.inf))
    return c


def test_ellipsoid_centre_refusal_is_below_the_exact_form():
    """`centre_outside` refuses a point set only when the exact form at it exceeds c: at c = the smallest float
    >= the exact form it refuses nothing, though the float form there often rounds above c (long points along the
    flattest axis of an ill-conditioned P: the form cancels); at c 1e-6 below the exact form it refuses all."""
    rng = np.random.default_rng(17)
    n, above_c = 3, 0
    for _ in range(40):
        Qm = np.linalg.qr(rng.normal(size=(n, n)))[0]
        P = Qm @ np.diag([1e-6, 1.0, 1e2]) @ Qm.T
        t0 = tg.EllipsoidTarget(P, 1.0)
        x = Qm[:, 0] * rng.uniform(1e2, 1e3) + rng.normal(size=n) * 1e-3
        z = rng.normal(size=n) if rng.random() < 0.5 else None
        pts = (x + (0 if z is None else z))[None]
        S = LohnerSet.from_boxes(pts, pts)
        exact = exact_form(t0.P, pts[0], z)
        c = above(exact)
        d = pts[0] - (0 if z is None else z)
        above_c += float(d @ t0.P @ d) > c
        assert not tg.EllipsoidTarget(P, c, centre=z).centre_outside(S)[0]
        assert tg.EllipsoidTarget(P, float(exact) * (1 - 1e-6), centre=z).centre_outside(S)[0]
    assert above_c >= 5          # the float form alone would have refused these (the margin is needed)
