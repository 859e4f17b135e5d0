"""verify_level and its cell test (certificates/verifier.py) on small 2-D systems whose answers are known exactly.

* `_inside_exclusion` against the exact maximum of `x^T P x` (or of `||x - centre||`) over the box's vertices,
  in rationals, at boxes where the float formula has no slack (a corner outside by 1e-16, cancellation in z^T P z);
* `_centre_lie` against `grad V(z) . f(z)` in rationals for a polynomial field;
* `classify_cells` on hand-placed cells of `x' = -x` / `x' = x` with `V = |x|^2`: each code (outside, excluded,
  proven through the Lipschitz bound or directly, counterexample, undecided), with a stand-in cell test whose
  constants are chosen, so the proof rule `g_hi(z) + L r (1 + 1e-12) < 0` is tested at its edge;
* `verify_level`: the verdict's counts (every cell examined is outside, excluded, proven or split:
  `n_cells = k^n + 2 (#split)`), its record of what was proven, and each inconclusive path (grid, budget, depth,
  the domain's faces), all in well under a second each.
"""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict
from fractions import Fraction
from itertools import product

import casadi as ca
import numpy as np
import pytest

from certroa.certificates import QuadraticCandidate, SoundCellTest, VerifierSettings, verify_level
from certroa.certificates import verifier as vmod
from certroa.certificates.verifier import _centre_lie, _contract, _inside_exclusion, classify_cells
from certroa.errors import ConfigError, VerificationError
from certroa.regions import Ball, Box, QuadraticSublevel
from certroa.regions.proof import subject_digest
from certroa.regions.proof_kinds import region_state
from certroa.systems import generic
from certroa.systems.bounds import f_norm, jac_norm
from certroa.testing import assume_verified

OUTSIDE, EXCLUDED, PROVEN, DIRECT, CEX = 1, 2, 3, 4, 5


@pytest.fixture(scope="module")
def stable():
    return generic(lambda x: ca.vertcat(-x[0], -x[1]), 2, name="minus_x")


@pytest.fixture(scope="module")
def cubic():
    """`x' = -x + x^3` per axis: with V = |x|^2, `Vdot = 2 sum x_i^2 (x_i^2 - 1)` (>= 0 where x_i^2 >= 1 dominate)."""
    return generic(lambda x: ca.vertcat(-x[0] + x[0] ** 3, -x[1] + x[1] ** 3), 2, name="cubic2")


def _g_cubic(X):
    return 2 * np.sum(X * X * (X * X - 1), 1)


def _ball(system, r=0.2, center=None):
    return assume_verified(Ball(r, 2, center=center), system, "f = -x: every ball around 0 is in the ROA")


# -- the exclusion test -----------------------------------------------------------------------------------------------
def _exact_max_q(P, lo, hi):
    Pf = [[Fraction(v) for v in row] for row in P.tolist()]
    best = None
    for v in product(*[(Fraction(a), Fraction(b)) for a, b in zip(lo, hi, strict=True)]):
        q = sum(v[i] * Pf[i][j] * v[j] for i in range(len(v)) for j in range(len(v)))
        best = q if best is None or q > best else best
    return best


def test_a_ball_drops_only_boxes_inside_it():
    E = Ball(1.0, 2, center=[0.5, -0.25])
    lo = np.array([[0.2, -0.65], [0.5 + 0.51 - 0.3, -0.25 - 0.4], [0.2, -0.65], [2.0, 2.0]])
    hi = np.array([[0.8, 0.15], [0.5 + 0.51 + 0.3, -0.25 + 0.4], [0.8 + 0.02, 0.15], [2.5, 2.5]])
    # box 0: centred on the centre, |h| = 0.5; box 1: |z - c| + |h| = 0.51 + 0.5 > 1 (the rule: a box is dropped
    # only when |z - c| + |h| <= radius); box 2: |h| just above 0.5 (still inside); box 3: far away
    np.testing.assert_array_equal(_inside_exclusion(E, lo, hi), [True, False, True, False])
    lo1, hi1 = np.array([[0.5 + 0.2 - 0.3, -0.25 - 0.4]]), np.array([[0.5 + 0.2 + 0.3, -0.25 + 0.4]])
    assert _inside_exclusion(E, lo1, hi1)[0]  # |z - c| + |h| = 0.2 + 0.5: inside although z != c
    assert not _inside_exclusion(Ball(1.0, 2), lo1, hi1)[0]  # the same box around the origin's ball: 1.2 > 1
    assert _inside_exclusion(None, lo, hi).tolist() == [False] * 4


def test_a_ball_keeps_a_box_whose_corner_is_outside_by_one_ulp():
    # h = (0.6, 0.8 + 1 ulp): ||h|| = 1 + 9e-17 in exact arithmetic, 1.0 in float; the corner h is outside B(0, 1)
    h = np.array([0.6, np.nextafter(0.8, 1.0)])
    assert Fraction(h[0]) ** 2 + Fraction(h[1]) ** 2 > 1 and np.linalg.norm(h) <= 1.0
    assert not _inside_exclusion(Ball(1.0, 2), -h[None], h[None])[0]
    assert _inside_exclusion(Ball(1.0, 2), -0.999 * h[None], 0.999 * h[None])[0]


def test_an_ellipsoid_drops_a_box_only_when_every_vertex_is_inside():
    rng = np.random.default_rng(11)
    for t in range(150):
        diag = t % 2 == 0
        p = rng.uniform(0.2, 3.0, 2)
        P = np.diag(p) if diag else np.array([[p[0], 0.4 * np.sqrt(p[0] * p[1])], [0.4 * np.sqrt(p[0] * p[1]), p[1]]])
        z, h = rng.uniform(-0.6, 0.6, 2), rng.uniform(0.01, 0.3, 2)
        lo, hi = z - h, z + h
        exact = _exact_max_q(P, lo, hi)
        below = float(exact) * (1 - 1e-9)  # a level just below the box's maximum: never dropped
        assert not _inside_exclusion(QuadraticSublevel(P, below), lo[None], hi[None])[0], t
        if diag:  # the vertex bound is exact for a diagonal P: a level just above it drops the box
            assert _inside_exclusion(QuadraticSublevel(P, float(exact) * (1 + 1e-9)), lo[None], hi[None])[0], t
    # the centred box of a diagonal P at a level equal to the float formula: kept whenever the exact max exceeds it
    kept = 0
    for _ in range(200):
        p, h = rng.uniform(0.2, 3.0, 2), rng.uniform(0.1, 1.0, 2)
        P = np.diag(p)
        c = float(np.einsum("i,ij,j->", h, np.abs(P), h))
        if _exact_max_q(P, -h, h) > c:
            kept += 1
            assert not _inside_exclusion(QuadraticSublevel(P, c), -h[None], h[None])[0]
    assert kept > 20


def test_an_ellipsoid_keeps_boxes_where_z_p_z_cancels():
    # P nearly singular along (1, -1): z^T P z at z = t (1, 1) is 2 eps' t^2, far below |z|^T |P| |z| = 4 t^2, so its
    # float value errs by ~1e-16 * 4 t^2, a large part of the value itself
    e = 1e-13
    P = np.array([[1.0, -(1.0 - e)], [-(1.0 - e), 1.0]])
    rng = np.random.default_rng(2)
    for _ in range(100):
        t = rng.uniform(1.0, 3.0)
        z, h = np.array([t, t * (1 + rng.uniform(-1e-12, 1e-12))]), np.array([1e-9, 1e-9])
        exact = _exact_max_q(P, z - h, z + h)
        c = float(exact) * (1 - 1e-6)
        assert not _inside_exclusion(QuadraticSublevel(P, c), (z - h)[None], (z + h)[None])[0]


# -- the centre's Lie derivative ------------------------------------------------------------------------------------
def test_centre_lie_encloses_the_exact_value_and_is_tight():
    s = generic(lambda x: ca.vertcat(-x[0] + x[1] * x[1], -x[1] - x[0] * x[1]), 2, name="poly")
    P = np.array([[1.5, 0.25], [0.25, 0.75]])
    cand = QuadraticCandidate(P)
    rng = np.random.default_rng(3)
    Z = rng.uniform(-2, 2, (200, 2))
    g_lo, g_hi = _centre_lie(s, cand, Z, 1e-12)
    for k, (a, b) in enumerate(Z.tolist()):
        x = (Fraction(a), Fraction(b))
        f = (-x[0] + x[1] * x[1], -x[1] - x[0] * x[1])
        grad = [2 * sum(Fraction(P[i, j]) * x[j] for j in range(2)) for i in range(2)]
        g = grad[0] * f[0] + grad[1] * f[1]
        scale = sum(abs(gi) * abs(fi) for gi, fi in zip(grad, f, strict=True))
        assert Fraction(g_lo[k]) <= g <= Fraction(g_hi[k]), k
        assert g_hi[k] - g_lo[k] <= 3e-12 * float(scale) + 1e-290, k
    g_lo0, g_hi0 = _centre_lie(s, cand, np.zeros((1, 2)), 1e-12)  # g(0) = 0 exactly: only the underflow guard
    assert g_lo0[0] < 0 < g_hi0[0] and g_hi0[0] <= 1e-299
    a, b = _centre_lie(s, cand, Z, 1e-6)  # the round-off slack is the setting's
    assert np.all(a <= g_lo) and np.all(b >= g_hi) and np.any(b - a > 1e-7)


# -- classify_cells ---------------------------------------------------------------------------------------------------
class FixedTest(SoundCellTest):
    """Test-only cell test: the Lipschitz constant and the covering radius are the given numbers."""

    name = "fixed"

    def __init__(self, lip, r):
        self.lip, self.r, self.seen = lip, r, []

    def lipschitz(self, hess_sup, grad_sup, f_sup, df_sup):
        self.seen.append((hess_sup, grad_sup, f_sup, df_sup))
        return np.full(hess_sup.shape, self.lip)

    def covering_radius(self, lo, hi):
        return np.full(lo.shape[0], self.r)


class AcceptAll(SoundCellTest):
    name = "accept_all"

    def accepted_unproven(self, lo, hi):
        return np.ones(lo.shape[0], bool)


class Spy(QuadraticCandidate):
    """Records what the verifier asks of the candidate (and may replace the direct bound by a number)."""

    def __init__(self, P, direct=None):
        super().__init__(P)
        self.calls, self.direct = [], direct

    def bounds_and_lie(self, system, lo, hi, level=None, exclude=None, lie=True):
        self.calls.append((lo.copy(), hi.copy(), level, exclude, lie))
        cb, d = super().bounds_and_lie(system, lo, hi, level, exclude, lie)
        if self.direct is not None and lie:
            d = np.full(lo.shape[0], self.direct)
        return cb, d


def _cells(*boxes):
    return np.array([b[0] for b in boxes], float), np.array([b[1] for b in boxes], float)


def test_each_cell_gets_its_code(stable, cubic):
    cand = QuadraticCandidate(np.eye(2))
    E = Ball(0.25, 2)
    lo, hi = _cells(([2.0, 2.0], [3.0, 3.0]),       # V >= 8 > 1: outside
                    ([-0.1, -0.1], [0.1, 0.1]),     # inside E
                    ([0.5, 0.25], [0.625, 0.375]),  # Vdot = -2 |x|^2 < 0: proven
                    ([-0.5, -0.5], [0.5, 0.5]))     # holds 0 (Vdot = 0) and reaches out of E: undecided
    for lie, proven in ((True, DIRECT), (False, PROVEN)):
        code, z = classify_cells(stable, cand, 1.0, E, lo, hi, VerifierSettings(use_lie_upper=lie))
        assert code.dtype == np.int8 and code.tolist() == [OUTSIDE, EXCLUDED, proven, 0]
        np.testing.assert_array_equal(z, 0.5 * (lo + hi))
    code, _ = classify_cells(stable, cand, 1.0, None, lo, hi, VerifierSettings())
    assert code.tolist() == [OUTSIDE, 0, DIRECT, 0]  # without E the cell around 0 is undecided
    # a cell whose value bound is exactly the level (v_lo = c) may meet {V <= c}: not outside, it is proven
    blo, bhi = _cells(([1.0, 0.0], [1.5, 0.5]))
    c_edge = float(cand.value_bounds(blo, bhi)[0][0])
    assert 0.999 < c_edge <= 1.0
    assert classify_cells(stable, cand, c_edge, None, blo, bhi, VerifierSettings())[0].tolist() == [DIRECT]
    # the cubic at c = 5: Vdot > 0 at (1.5, 1.5)
    lo2, hi2 = _cells(([1.375, 1.375], [1.625, 1.625]),  # centre (1.5, 1.5): V = 4.5 <= 5, Vdot > 0: counterexample
                      ([1.5, 1.5], [2.0, 1.75]),          # centre V = 5.70 > 5 (the cell reaches V <= 5): undecided
                      ([-0.125, -0.125], [0.125, 0.125]))  # centre 0: g(0) = 0, g_lo < 0: undecided
    code, _ = classify_cells(cubic, cand, 5.0, None, lo2, hi2, VerifierSettings())
    assert code.tolist() == [CEX, 0, 0] and _g_cubic(np.array([[1.75, 1.625]]))[0] > 0
    # a centre inside E (the cell reaches out of it) is no counterexample
    code, _ = classify_cells(cubic, cand, 5.0, Ball(0.15, 2, center=[1.5, 1.5]), lo2, hi2, VerifierSettings())
    assert code.tolist() == [0, 0, 0]
    code, _ = classify_cells(cubic, cand, 5.0, Ball(0.2, 2, center=[1.5, 1.5]), lo2, hi2, VerifierSettings())
    assert code.tolist() == [EXCLUDED, 0, 0]  # |h| = 0.177 <= 0.2: the whole cell is in E


def test_a_strategy_that_accepts_everything_still_drops_outside_cells_first(stable):
    lo, hi = _cells(([2.0, 2.0], [3.0, 3.0]), ([-0.5, -0.5], [0.5, 0.5]), ([-0.1, -0.1], [0.1, 0.1]))
    code, _ = classify_cells(stable, QuadraticCandidate(np.eye(2)), 1.0, Ball(0.25, 2), lo, hi, VerifierSettings(),
                             AcceptAll())
    assert code.tolist() == [OUTSIDE, PROVEN, PROVEN]
    v = verify_level(stable, QuadraticCandidate(np.eye(2)), 1.0, cell_test=AcceptAll())
    assert v.verified and not v.proven and v.strategy == "accept_all"  # only the production test proves anything
    assert v.n_cells == 16 and v.depth_reached == 0  # the first grid decided at once: no split


@pytest.mark.parametrize("frac, expect", [(0.999, PROVEN), (1.001, 0)])
def test_the_lipschitz_rule_is_g_hi_plus_l_r(stable, frac, expect):
    cand = QuadraticCandidate(np.eye(2))
    lo, hi = _cells(([0.5, 0.25], [0.625, 0.375]))
    z = 0.5 * (lo + hi)
    g = -2.0 * float(np.sum(z * z))  # g(z) = -2 |z|^2
    s = VerifierSettings(use_lie_upper=False)
    for lip, r in ((-g * frac, 1.0), (1.0, -g * frac), (-g * frac / 4, 4.0)):
        t = FixedTest(lip, r)
        code, _ = classify_cells(stable, cand, 1.0, None, lo, hi, s, t)
        assert code.tolist() == [expect]
        hess, grad, fs, dfs = t.seen[0]
        cb = cand.cell_bounds(lo, hi)
        np.testing.assert_array_equal(hess, cb.hess_sup)
        np.testing.assert_array_equal(grad, cb.grad_sup)
        np.testing.assert_array_equal(fs, f_norm(stable, lo, hi))
        np.testing.assert_array_equal(dfs, jac_norm(stable, lo, hi))


def test_the_lipschitz_rule_sees_only_the_cells_the_direct_bound_left(stable):
    cand = Spy(np.eye(2), direct=None)
    lo, hi = _cells(([0.5, 0.25], [0.625, 0.375]), ([-0.5, -0.5], [0.5, 0.5]), ([0.25, 0.5], [0.375, 0.625]))
    t = SpyTest()
    code, _ = classify_cells(stable, cand, 1.0, None, lo, hi, VerifierSettings(), t)
    assert code.tolist() == [DIRECT, 0, DIRECT]
    (hess, grad, fs, dfs), = t.seen
    cb = cand.cell_bounds(lo[1:2], hi[1:2])
    np.testing.assert_array_equal(hess, cb.hess_sup)
    np.testing.assert_array_equal(grad, cb.grad_sup)
    np.testing.assert_array_equal(fs, f_norm(stable, lo[1:2], hi[1:2]))
    np.testing.assert_array_equal(dfs, jac_norm(stable, lo[1:2], hi[1:2]))
    np.testing.assert_array_equal(t.radius_of[0][0], lo[1:2])


class SpyTest(SoundCellTest):
    name = "spy"

    def __init__(self):
        self.seen, self.radius_of = [], []

    def lipschitz(self, hess_sup, grad_sup, f_sup, df_sup):
        self.seen.append((hess_sup, grad_sup, f_sup, df_sup))
        return super().lipschitz(hess_sup, grad_sup, f_sup, df_sup)

    def covering_radius(self, lo, hi):
        self.radius_of.append((lo, hi))
        return super().covering_radius(lo, hi)


def test_the_candidate_is_asked_about_the_live_cells_with_the_level_and_exclusion(stable):
    E = Ball(0.25, 2)
    lo, hi = _cells(([2.0, 2.0], [3.0, 3.0]), ([0.5, 0.25], [0.625, 0.375]), ([-0.1, -0.1], [0.1, 0.1]),
                    ([0.25, 0.5], [0.375, 0.625]))
    for mult, lie in ((True, True), (False, True), (True, False)):
        cand = Spy(np.eye(2))
        classify_cells(stable, cand, 0.75, E, lo, hi, VerifierSettings(multipliers=mult, use_lie_upper=lie))
        (clo, chi, level, ex, lie_arg), = cand.calls
        np.testing.assert_array_equal(clo, lo[[1, 3]])  # neither the outside nor the excluded cell
        np.testing.assert_array_equal(chi, hi[[1, 3]])
        assert (level, ex, lie_arg) == ((0.75, E, lie) if mult else (None, None, lie))


@pytest.mark.parametrize("direct, expect", [(-1e-300, DIRECT), (0.0, PROVEN), (np.nan, PROVEN)])
def test_a_direct_bound_proves_only_when_below_zero(stable, direct, expect):
    # the cell is provable by the Lipschitz rule anyway: a direct bound that is not < 0 leaves it to that rule
    code, _ = classify_cells(stable, Spy(np.eye(2), direct=direct), 1.0, None, *_cells(([0.5, 0.25], [0.625, 0.375])),
                             VerifierSettings())
    assert code.tolist() == [expect]


def test_the_field_error_of_a_linear_change_is_charged_on_both_rules(stable):
    lo, hi = _cells(([0.5, 0.25], [0.625, 0.375]))
    cand = QuadraticCandidate(np.eye(2))
    cb = cand.cell_bounds(lo, hi)
    fs = float(f_norm(stable, lo, hi)[0])
    charge = float(cb.grad_sup[0]) * fs  # delta * this is added to each bound
    s = generic(lambda x: ca.vertcat(-x[0], -x[1]), 2, name="minus_x_moved")
    for rule, settings in (("direct", VerifierSettings()), ("lipschitz", VerifierSettings(use_lie_upper=False))):
        if rule == "direct":
            bound = -1.0
            c_low = Spy(np.eye(2), direct=bound)
        else:
            c_low = FixedTest(0.0, 0.0)  # L r = 0: the bound is g_hi(z) itself
            z = 0.5 * (lo + hi)
            bound = -2.0 * float(np.sum(z * z))
        for frac, expect in ((0.999, {"direct": DIRECT, "lipschitz": PROVEN}[rule]), (1.001, 0)):
            s.meta["field_rel_error"] = -bound / charge * frac
            if rule == "direct":
                # above the threshold the Lipschitz rule (L r = 0: g_hi(z) = -0.83, plus the charge ~1) fails too
                code, _ = classify_cells(s, c_low, 1.0, None, lo, hi, settings, FixedTest(0.0, 0.0))
                assert code.tolist() == [expect]
            else:
                code, _ = classify_cells(s, cand, 1.0, None, lo, hi, settings, c_low)
                assert code.tolist() == [expect]
    s.meta.pop("field_rel_error")


def test_contract_keeps_the_part_in_the_level_set_and_flags_empty_cells():
    class Contracting(QuadraticCandidate):
        def contract(self, lo, hi, c):
            out_lo, out_hi = lo - 1.0, hi.copy()  # row 0: wider than the cell (clipped back)
            out_lo[1], out_hi[1] = [0.7, 0.2], [0.6, 0.3]  # row 1: empty (lo' > hi' on axis 0)
            out_hi[0, 1] = 0.25  # row 0: cut on axis 1
            out_lo[2], out_hi[2] = [0.3, 0.1], [0.3, 0.4]  # row 2: a segment (zero width on axis 0), not empty
            return out_lo, out_hi

    lo, hi = _cells(([0.0, 0.0], [0.5, 0.5]), ([0.25, 0.0], [0.5, 0.5]), ([0.0, 0.0], [0.5, 0.5]))
    s = VerifierSettings()
    clo, chi, empty = _contract(Contracting(np.eye(2)), 1.0, lo, hi, s)
    np.testing.assert_array_equal(clo, [[0.0, 0.0], [0.5, 0.2], [0.3, 0.1]])
    np.testing.assert_array_equal(chi, [[0.5, 0.25], [0.5, 0.2], [0.3, 0.4]])  # the empty one: a point of its cell
    assert empty.tolist() == [False, True, False]
    same = _contract(Contracting(np.eye(2)), 1.0, lo, hi, VerifierSettings(contract=False))
    assert same[0] is lo and same[1] is hi and same[2].tolist() == [False] * 3
    plain = _contract(_NoContract(np.eye(2)), 1.0, lo, hi, s)
    assert plain[0] is lo and plain[1] is hi and plain[2].tolist() == [False] * 3


class _NoContract(QuadraticCandidate):
    def contract(self, lo, hi, c):
        return None


# -- verify_level -------------------------------------------------------------------------------------------------
def _accounting(v, k=4, n=2):
    """Every cell examined is outside, excluded, proven or split in two; a verified verdict leaves none."""
    split = (v.n_cells - k ** n) // 2
    assert v.n_cells == k ** n + 2 * split
    assert v.n_outside + v.n_excluded + v.n_proven + split == v.n_cells
    assert 0 <= v.n_proven_direct <= v.n_proven


def test_a_verified_verdict_counts_every_cell_and_records_the_claim(stable):
    cand = QuadraticCandidate(np.diag([1.0, 2.0]))
    E = _ball(stable)
    s = VerifierSettings(max_depth=20)
    v = verify_level(stable, cand, 1, exclude=E, settings=s)  # an int level is read as a float
    assert v.status == "verified" and v.verified and v.proven and v.c == 1.0 and isinstance(v.c, float)
    assert v.reason == "Vdot < 0 proven on every cell of {V <= c} outside the exclusion"
    _accounting(v)
    assert v.n_excluded > 0 and v.n_proven > 0 and v.n_unresolved == 0 and not v.domain_boundary
    assert v.n_outside + v.n_proven + v.n_excluded < v.n_cells and v.depth_reached >= 1  # some cells were split
    assert v.counterexamples.shape == v.counterexample_lo.shape == v.counterexample_hi.shape == (0, 2)
    assert v.settings == asdict(s) and v.strategy == "production" and 0 < v.time_s < 60
    assert v.n_proven_direct > 0  # the quadratic candidate's direct bound proves most cells ...
    lip = verify_level(stable, cand, 1.0, exclude=E, settings=s.override(use_lie_upper=False))
    assert lip.verified and lip.n_proven_direct == 0 and lip.n_proven > 0  # ... and none without it
    _accounting(lip)
    assert v.system == stable.fingerprint and v.candidate == cand.identity() and v.coordinates is None
    blo, bhi = cand.sublevel_box(1.0)
    assert v.domain == {"lo": blo.tolist(), "hi": bhi.tolist(), "contains_sublevel": True}
    assert v.exclusion == {"type": "ball", "subject": subject_digest(E), "state": region_state(E)}
    assert v.exclusion_record is E.proof
    ev = v.evidence()
    assert "exclusion_record" not in ev and ev["status"] == "verified" and ev["counterexamples"] == []
    assert ev["n_cells"] == v.n_cells and ev["domain"] == v.domain
    # the same verdict from pieces on an executor, and from small batches
    with ThreadPoolExecutor(2) as ex:
        w = verify_level(stable, cand, 1.0, exclude=E, settings=s, executor=ex, piece_cells=5)
    u = verify_level(stable, cand, 1.0, exclude=E, settings=s.override(batch=7))
    with ThreadPoolExecutor(2) as ex:  # the workers use the caller's cell test, not the production one
        a = verify_level(stable, cand, 1.0, settings=VerifierSettings(max_depth=3), executor=ex, cell_test=AcceptAll())
    assert a.verified and a.strategy == "accept_all"
    for other in (w, u):
        assert other.status == "verified" and (other.n_cells, other.n_proven, other.n_proven_direct, other.n_outside,
                                               other.n_excluded, other.depth_reached) == (
            v.n_cells, v.n_proven, v.n_proven_direct, v.n_outside, v.n_excluded, v.depth_reached)


def test_a_refuted_verdict_returns_real_counterexamples_in_their_cells(cubic):
    cand = QuadraticCandidate(np.eye(2))
    E = assume_verified(Ball(0.5, 2), cubic, "Vdot < 0 on 0 < |x| < 1")
    for k in (3, 64):
        v = verify_level(cubic, cand, 5.0, exclude=E, settings=VerifierSettings(max_counterexamples=k))
        assert v.status == "refuted" and not v.verified and v.reason.startswith("Vdot >= 0 at ")
        X = v.counterexamples
        assert 0 < X.shape[0] <= k and v.counterexample_lo.shape == v.counterexample_hi.shape == X.shape
        assert np.all(_g_cubic(X) >= 0) and np.all(np.sum(X * X, 1) <= 5.0) and not np.any(E.contains(X))
        assert np.all((v.counterexample_lo <= X) & (X <= v.counterexample_hi))
        np.testing.assert_array_equal(X, 0.5 * (v.counterexample_lo + v.counterexample_hi))
        assert len(v.evidence()["counterexamples"]) == min(8, X.shape[0])  # the evidence keeps the first 8
        np.testing.assert_array_equal(v.evidence()["counterexample_lo"], v.counterexample_lo[:8])
        n_bad = int(v.reason.split()[4])
        assert n_bad >= X.shape[0] and (k == 64 or X.shape[0] == min(k, n_bad))
    v0 = verify_level(cubic, cand, 5.0, exclude=E, settings=VerifierSettings(max_counterexamples=0))
    assert v0.status == "refuted" and v0.counterexamples.shape == (0, 2)


def test_inconclusive_paths_say_why(stable):
    cand = QuadraticCandidate(np.eye(2))
    # the initial grid alone exceeds the budget
    v = verify_level(stable, cand, 1.0, settings=VerifierSettings(initial_split=10, max_cells=99))
    assert v.status == "inconclusive" and v.n_unresolved == 100 and v.n_cells == 0
    assert v.reason == "the initial grid has initial_split^n = 10^2 = 100 cells, more than max_cells=99"
    assert v.depth_reached == 0
    big = verify_level(stable, cand, 1.0, settings=VerifierSettings(initial_split=12, max_cells=99))
    assert big.n_unresolved == 144
    v = verify_level(stable, cand, 1.0, exclude=_ball(stable),
                     settings=VerifierSettings(initial_split=10, max_cells=100))
    assert v.reason.startswith("cell budget")  # a grid of exactly max_cells cells is examined
    # without E the cells around 0 (Vdot(0) = 0) are never proven: max_depth
    v = verify_level(stable, cand, 1.0, settings=VerifierSettings(max_depth=3))
    assert v.status == "inconclusive" and v.reason.endswith("cells still undecided at max_depth=3")
    assert v.depth_reached == 3 and v.n_unresolved == int(v.reason.split()[0]) > 0  # one batch: no queue left
    small = verify_level(stable, cand, 1.0, settings=VerifierSettings(max_depth=3, batch=3))
    n_deep = int(small.reason.split()[0])
    assert small.status == "inconclusive" and small.n_unresolved > n_deep > 0  # the deep cells and the queue
    assert v.counterexample_lo.shape[0] > 0 and v.counterexamples.shape == (0, 2)
    assert np.all(v.counterexample_lo <= 0) and np.all(v.counterexample_hi >= 0)  # the deep cells hold 0
    # initial cells of side ~1/2, three bisections: an eighth of the area
    np.testing.assert_allclose(np.prod(v.counterexample_hi - v.counterexample_lo, 1), 0.25 / 8, rtol=1e-6)
    # the cell budget
    full = verify_level(stable, cand, 1.0, exclude=_ball(stable))
    v = verify_level(stable, cand, 1.0, exclude=_ball(stable), settings=VerifierSettings(max_cells=full.n_cells - 1))
    assert v.status == "inconclusive" and v.reason == f"cell budget max_cells={full.n_cells - 1} exhausted"
    assert v.n_unresolved > 0 and v.n_cells <= full.n_cells - 1
    assert verify_level(stable, cand, 1.0, exclude=_ball(stable),
                        settings=VerifierSettings(max_cells=full.n_cells)).status == "verified"
    # a budget of one grid: the first 16 cells are examined, the children of the undecided ones are unresolved
    v = verify_level(stable, cand, 1.0, settings=VerifierSettings(max_cells=16))
    assert v.reason == "cell budget max_cells=16 exhausted" and v.n_cells == 16
    assert v.n_unresolved == 2 * (16 - v.n_outside - v.n_excluded - v.n_proven) > 0


def test_cells_emptied_by_contract_count_as_outside(stable):
    # a tilted ellipse: the corner cells of the grid on its bounding box miss it; contracted to empty, they are outside
    cand = QuadraticCandidate(np.array([[1.0, 0.9], [0.9, 1.0]]))
    v = verify_level(stable, cand, 1.0, settings=VerifierSettings(max_depth=2))  # no E: undecided around 0
    assert v.status == "inconclusive" and v.n_outside > 0 and v.n_excluded == 0


class _NoBox(QuadraticCandidate):
    def sublevel_box(self, c):
        return None


def test_the_domain_faces_are_checked_first(stable):
    cand, E = _NoBox(np.eye(2)), _ball(stable)
    v = verify_level(stable, cand, 1.0, exclude=E, domain=Box([-2.0, -1.5], [1.5, 2.0]))
    assert v.status == "verified" and v.domain == {"lo": [-2.0, -1.5], "hi": [1.5, 2.0], "contains_sublevel": False}
    assert v.n_cells >= 2 * 2 * 4 + 4 ** 2  # the face cells count too: 2n faces of 4^(n-1) cells, then the grid
    # the level set reaches the boundary: a face cell's centre has V <= c
    v = verify_level(stable, cand, 1.0, exclude=E, domain=(-0.9 * np.ones(2), np.ones(2)))
    assert v.status == "inconclusive" and v.domain_boundary
    assert v.reason == "the sublevel set {V <= c} reaches the boundary of the domain"
    # the boundary touches the level set only at the point (1, 0) of the face x1 = 1: unprovable in any depth
    v = verify_level(stable, cand, 1.0, exclude=E, domain=(-2 * np.ones(2), np.array([1.0, 2.0])),
                     settings=VerifierSettings(max_depth=4))
    assert v.status == "inconclusive" and v.domain_boundary
    assert v.reason == "could not prove V > c on the domain boundary within the budget"
    v = verify_level(stable, cand, 1.0, exclude=E, domain=(-2 * np.ones(2), np.array([1.0, 2.0])),
                     settings=VerifierSettings(max_cells=200))
    assert v.status == "inconclusive" and v.domain_boundary and v.n_cells > 200 - 64


def test_what_verify_level_refuses(stable):
    cand = QuadraticCandidate(np.eye(2))
    with pytest.raises(ConfigError, match=r"candidate lives in R\^3, system in R\^2"):
        verify_level(stable, QuadraticCandidate(np.eye(3)), 1.0)
    msg = (r"^exclude must be a verified QuadraticSublevel or Ball in R\^n lying in the ROA \(e\.g\. "
           r"certroa\.certificates\.sep_neighbourhood\(system\)\)$")
    for bad in (Box([-0.1, -0.1], [0.1, 0.1]), assume_verified(Ball(0.1, 3), stable, "wrong n")):
        with pytest.raises(ConfigError, match=msg):
            verify_level(stable, cand, 1.0, exclude=bad)
    with pytest.raises(VerificationError, match=r"^exclude 'ball' is not a proven \(verified\) set"):
        verify_level(stable, cand, 1.0, exclude=Ball(0.1, 2))  # a reference set proves nothing
    other = generic(lambda x: ca.vertcat(-x[0], -2.0 * x[1]), 2, name="other")
    with pytest.raises(VerificationError, match=r"^exclude 'ball' cannot be trusted"):
        verify_level(other, cand, 1.0, exclude=_ball(stable))  # proven for another system
    Eq = assume_verified(QuadraticSublevel(np.eye(2), 0.04), stable, "f = -x")
    v = verify_level(stable, cand, 1.0, exclude=Eq)
    assert v.verified and v.exclusion["type"] == "quadratic_sublevel" and v.n_excluded > 0
    assert vmod._check_exclusion(None, stable) is None


def test_a_linear_change_of_coordinates_is_recorded(stable):
    from certroa.systems.transform import linear_change

    sy = linear_change(stable, np.array([[2.0, 0.5], [0.0, 1.0]]))
    v = verify_level(sy, QuadraticCandidate(np.eye(2)), 1.0, settings=VerifierSettings(initial_split=10, max_cells=1))
    assert v.status == "inconclusive"  # the claim is recorded whatever the outcome
    assert v.coordinates == {**sy.meta["linear_change"], "field_rel_error": sy.meta["field_rel_error"]}
    assert v.coordinates["field_rel_error"] > 0 and v.system == sy.fingerprint
