"""ExpressionCandidate's bound formulas against exact rational references (issue #20 item 4, mutation gate).

* `_taylor_upper` / `_form` / `quad_bound` are fed adversarial interval inputs (wide "point" enclosures, signed
  Hessian entries, anisotropic cells) through stub tapes, and compared with the module docstring's formulas in
  `fractions.Fraction` (exact interval arithmetic; production rounds outward, so it may only be above, by ulps);
* the mean-value value bound of `V = x1^2 - 2 x1 x2 + x2^2` and `|grad V|`, `||Hess V||_2` on dyadic cells,
  where every quantity is exact by hand;
* the multiplier, `second_order` and `bounds_and_lie` switches on a linear field, and degenerate cells at the
  origin, where an upper bound of `g = 0` must not be negative (the `+ 1e-300` guards).
"""

from fractions import Fraction as Fr

import casadi as ca
import numpy as np
import pytest

from certroa.certificates.expression import ExpressionCandidate
from certroa.certificates.expression.candidate import quad_bound
from certroa.errors import ConfigError
from certroa.systems import generic

SUM = Fr(1, 10**12)


class Stub:
    """A tape whose `interval` returns fixed `(m, k)` ends whatever it is asked (an adversarial enclosure)."""

    def __init__(self, lo, hi):
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)

    def interval(self, a, b):
        return self.lo, self.hi


def linear():
    """f = A x with A = [[1/2, 1], [-1, -1]]; with V = |x|^2, g = x1^2 - 2 x2^2 (its CasADi form keeps 2 x1 x2
    terms that cancel only in exact arithmetic, so the natural bound pays for the dependency)."""
    return generic(lambda x: ca.vertcat(0.5 * x[0] + x[1], -x[0] - x[1]), 2, name="linear")


# -- exact references -------------------------------------------------------------------------------------
def i_mul(a, b):
    p = [a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1]]
    return min(p), max(p)


def i_sub(a, b):
    return a[0] - b[1], a[1] - b[0]


def mag(a):
    return max(abs(a[0]), abs(a[1]))


def q_ref(h, H):
    """sum_i max(H_ii hi, 0) h_i^2 + sum_{i != j} |H_ij| h_i h_j, H a dict (i, j) -> (lo, hi)."""
    n = len(h)
    return sum((max(H[i, i][1], 0) * h[i] * h[i] if i == j else mag(H[i, j]) * h[i] * h[j])
               for i in range(n) for j in range(n))


def form_ref(g, dg, H, h):
    lin = sum(mag(d) * hi for d, hi in zip(dg, h, strict=True))
    return g[1] + (lin + q_ref(h, H) / 2) * (1 + SUM) + SUM * abs(g[1])


def taylor_ref(p, H, h, level):
    """p: point ends {g, dg[i], V, dV[i]} (lo, hi); H: {("g"|"V", i, j): (lo, hi)}; exact `_taylor_upper`."""
    n = len(h)
    Hg = {(i, j): H["g", i, j] for i in range(n) for j in range(n)}
    plain = form_ref(p["g"], p["dg"], Hg, h)
    if level is None:
        return plain
    gm = [(d[0] + d[1]) / 2 for d in p["dg"]]
    gv = [(d[0] + d[1]) / 2 for d in p["dV"]]
    lam = max(Fr(0), sum(h[i] ** 2 * gm[i] * gv[i] for i in range(n)) / sum(h[i] ** 2 * gv[i] ** 2 for i in range(n)))
    L = (lam, lam)
    u = p["g"][0] + i_mul(L, i_sub((level, level), p["V"]))[0], p["g"][1] + i_mul(L, i_sub((level, level), p["V"]))[1]
    du = [i_sub(p["dg"][i], i_mul(L, p["dV"][i])) for i in range(n)]
    Hu = {(i, j): i_sub(Hg[i, j], i_mul(L, H["V", i, j])) for i in range(n) for j in range(n)}
    return min(plain, form_ref(u, du, Hu, h))


def stub_inputs(rng, n, m):
    """Random dyadic interval inputs (ends k / 64), point enclosures up to 1/8 wide, signed Hessians."""
    def iv(scale):
        a = rng.integers(-64, 64, (m,)) * scale / 64
        return a, a + rng.integers(0, 9, (m,)) / 64
    P = {"g": iv(1.0), "V": iv(1.0), "dg": [iv(2.0) for _ in range(n)], "dV": [iv(2.0) for _ in range(n)]}
    H = {(w, i, j): iv(3.0) for w in "gV" for i in range(n) for j in range(n)}
    for i in range(n):  # the gradient means of V and g agree for half the cells (lam > 0), oppose for the rest
        sign = np.where(np.arange(m) % 2 == 0, 1.0, -1.0)
        P["dg"][i] = (sign * np.abs(P["dV"][i][0]) + 0.25, sign * np.abs(P["dV"][i][0]) + 0.5)
    return P, H


def stub_tapes(P, H, n, m):
    pt = [P["g"], *P["dg"], P["V"], *P["dV"]]
    t1 = Stub(np.stack([a for a, _ in pt], 1), np.stack([b for _, b in pt], 1))
    hs = [H[w, i, j] for w in "gV" for i in range(n) for j in range(n)]  # read back row-major as H[i, j]
    t2 = Stub(np.stack([a for a, _ in hs], 1), np.stack([b for _, b in hs], 1))
    return t1, t2


@pytest.mark.parametrize("n", [2, 3])
def test_taylor_and_multiplier_forms_match_exact_interval_arithmetic(n):
    m = 40
    rng = np.random.default_rng(n)
    P, H = stub_inputs(rng, n, m)
    t1, t2 = stub_tapes(P, H, n, m)
    cand = ExpressionCandidate(generic(lambda x: -x, n), "+".join(f"x{i + 1}**2" for i in range(n)))
    h = rng.integers(1, 9, (m, n)) / 64  # anisotropic cells
    z = rng.integers(-32, 32, (m, n)) / 64
    level = 0.375
    got_plain = cand._taylor_upper(t1, t2, z - h, z + h, None)
    got_mult = cand._taylor_upper(t1, t2, z - h, z + h, level)
    better = 0
    for k in range(m):
        pk = {"g": (Fr(P["g"][0][k]), Fr(P["g"][1][k])), "V": (Fr(P["V"][0][k]), Fr(P["V"][1][k])),
              "dg": [(Fr(a[k]), Fr(b[k])) for a, b in P["dg"]], "dV": [(Fr(a[k]), Fr(b[k])) for a, b in P["dV"]]}
        Hk = {key: (Fr(a[k]), Fr(b[k])) for key, (a, b) in H.items()}
        hk = [Fr(v) for v in h[k]]
        for got, lev in ((got_plain[k], None), (got_mult[k], Fr(level))):
            ref = taylor_ref(pk, Hk, hk, lev)
            assert abs(Fr(got) - ref) <= Fr(1, 10**14) * (1 + abs(ref))  # outward rounding and a float lam: ulps
        better += got_mult[k] < got_plain[k] - 1e-6
    assert better >= 3  # the multiplier form is the smaller one on some cells (and is exercised)


def test_quad_bound_exact():
    h = np.array([[0.5, 0.25, 1.0]])
    Hlo = np.array([[[-3.0, -2.0, 0.5], [-2.0, 1.0, -4.0], [0.5, -4.0, -1.0]]])
    Hhi = np.array([[[-1.0, 1.0, 0.75], [1.0, 2.0, 3.0], [0.75, 3.0, -0.5]]])
    # diagonal: max(-1, 0) .25 + max(2, 0) .0625 + max(-0.5, 0) 1;
    # off-diagonal, twice each: |H12| = 2 at h1 h2 = 1/8, |H13| = .75 at 1/2, |H23| = 4 at 1/4
    want = 0 + 2 * 0.0625 + 0 + 2 * (2 * 0.125 + 0.75 * 0.5 + 4 * 0.25)
    assert quad_bound(h, Hlo, Hhi).tolist() == [want]


def test_mean_value_bounds_and_gradient_hessian_sups_exact():
    """V = x1^2 - 2 x1 x2 + x2^2 (written expanded) on cells of half-width 1/32: the mean-value form
    V(z) -+ sum_i max|dV/dx_i| h_i is far tighter than the natural extension and is what both bounds return."""
    system = linear()
    cand = ExpressionCandidate(system, "x1**2 - 2*x1*x2 + x2**2")
    z = np.array([[1.5, 1.0], [0.75, 0.5], [1.0, 1.0]])
    h = np.array([[1 / 32, 1 / 32], [1 / 64, 1 / 16], [1 / 32, 1 / 32]])
    lo, hi = z - h, z + h
    vb, cb = cand.value_bounds(lo, hi), cand.cell_bounds(lo, hi)
    for k in range(3):
        (z1, z2), (h1, h2) = (Fr(v) for v in z[k]), (Fr(v) for v in h[k])
        vz = (z1 - z2) ** 2
        d1 = (2 * (z1 - h1) - 2 * (z2 + h2), 2 * (z1 + h1) - 2 * (z2 - h2))  # dV/dx1 = 2 x1 - 2 x2 over the cell
        spread = (mag(d1) * h1 + mag(d1) * h2) * (1 + SUM) + SUM * abs(vz)  # |dV/dx2| = |dV/dx1|
        for got in (vb, (cb.v_lo, cb.v_hi)):
            assert abs(Fr(got[0][k]) - (vz - spread)) < Fr(1, 10**14)  # outward rounding of V(z): ulps
            assert abs(Fr(got[1][k]) - (vz + spread)) < Fr(1, 10**14)
        g_sup = np.sqrt(2.0) * float(mag(d1)) * (1 + 1e-12)
        assert abs(cb.grad_sup[k] - g_sup) <= 1e-14 * g_sup  # outward rounding of the slopes
        assert 4.0 <= cb.hess_sup[k] <= 4.0 * (1 + 1e-9)  # |Hess V| = [[2, 2], [2, 2]], norm 4


def test_degenerate_cell_at_the_origin_keeps_its_guards():
    """On the cell {0}: V(0) = 0 and g(0) = 0 exactly, every slope 0; the bounds must still enclose 0."""
    system = linear()
    cand = ExpressionCandidate(system, "x1**2 + x2**2")
    z = np.zeros((1, 2))
    v_lo, v_hi = cand.value_bounds(z, z)
    cb = cand.cell_bounds(z, z)
    assert v_lo[0] <= 0.0 <= v_hi[0] and cb.v_lo[0] <= 0.0 <= cb.v_hi[0]
    assert cand.lie_upper(system, z, z)[0] >= 0.0
    assert cand.lie_upper(system, z, z, level=1.0)[0] >= 0.0


def cells():
    z = np.array([[0.5, 0.125], [0.75, -0.25], [-0.5, 0.25]])  # z1^2 > 2 z2^2: grad g . grad V > 0
    return z - 1 / 64, z + 1 / 64


def test_multiplier_switch_and_second_order_switch():
    system = linear()
    lo, hi = cells()
    full = ExpressionCandidate(system, "x1**2 + x2**2")
    level = full.value(0.5 * (lo + hi))  # a level through each centre: u(z) = g(z), the slope cancelled
    plain = full.lie_upper(system, lo, hi)
    mult = np.array([full.lie_upper(system, lo[k:k + 1], hi[k:k + 1], level=level[k])[0] for k in range(3)])
    assert np.all(mult < plain - 1e-3)  # the level multiplier lowers every bound here
    no_mult = ExpressionCandidate(system, "x1**2 + x2**2", multiplier=False)
    np.testing.assert_array_equal(no_mult.lie_upper(system, lo, hi, level=level[0]), plain)
    first = ExpressionCandidate(system, "x1**2 + x2**2", second_order=False)
    natural = first.lie_upper(system, lo, hi)
    assert np.all(natural > plain + 1e-3)  # the natural extension pays for the cancelling 2 x1 x2 terms
    # the exact sup of g = x1^2 - 2 x2^2 over each cell is below every bound, and the Taylor form is close to it
    x2_min = np.where((lo[:, 1] <= 0) & (hi[:, 1] >= 0), 0.0, np.minimum(lo[:, 1] ** 2, hi[:, 1] ** 2))
    sup = np.maximum(lo[:, 0] ** 2, hi[:, 0] ** 2) - 2 * x2_min
    assert np.all(sup <= plain) and np.all(plain - sup < 3 * (1 / 64) ** 2)


def test_bounds_and_lie_switches():
    system = linear()
    lo, hi = cells()
    cand = ExpressionCandidate(system, "x1**2 + x2**2")
    cb, lie = cand.bounds_and_lie(system, lo, hi, level=0.2)
    assert np.all(cb.v_lo == -np.inf) and np.all(cb.v_hi == np.inf) and np.all(cb.hess_sup == np.inf)
    assert np.all(cb.grad_sup == np.inf)  # no field error: the verifier's Lipschitz fallback stays off
    np.testing.assert_array_equal(lie, cand.lie_upper(system, lo, hi, level=0.2))
    assert np.any(lie != cand.lie_upper(system, lo, hi))
    assert cand.bounds_and_lie(system, lo, hi, lie=False)[1] is None
    system.meta["field_rel_error"] = 1e-9
    cb = cand.bounds_and_lie(system, lo, hi)[0]
    np.testing.assert_array_equal(cb.grad_sup, cand.cell_bounds(lo, hi).grad_sup)
    assert np.all(np.isfinite(cb.grad_sup)) and np.all(cb.hess_sup == np.inf)


def test_another_systems_symbol_is_refused_and_identity_keeps_the_formula():
    a, b = linear(), linear()  # the same n, the same equations, another state symbol
    cand = ExpressionCandidate(a, "x1**2 + x2**2")
    with pytest.raises(ConfigError, match="another system's state symbol"):
        cand.lie_upper(b, *cells())
    assert cand.identity()["formula"] == "x1**2 + x2**2"
    assert ExpressionCandidate(a, lambda x: x[0] ** 2 + x[1] ** 2).identity()["formula"] is None


def test_point_enclosures_hold_the_exact_values():
    """value_enclosure / lie_enclosure at dyadic states, where V = x1^2 + x2^2 and g = x1^2 - 2 x2^2 are exact."""
    system = linear()
    cand = ExpressionCandidate(system, "x1**2 + x2**2")
    X = np.array([[0.5, 0.125], [-0.75, 0.25], [1.5, -2.0]])
    v, g = X[:, 0] ** 2 + X[:, 1] ** 2, X[:, 0] ** 2 - 2 * X[:, 1] ** 2
    for (lo, hi), exact in ((cand.value_enclosure(X), v), (cand.lie_enclosure(system, X), g)):
        assert lo.shape == hi.shape == (3,)
        assert np.all(lo <= exact) and np.all(exact <= hi)
        assert np.all(hi - lo <= 1e-14 * (1 + np.abs(exact)))  # a few ulps wide
