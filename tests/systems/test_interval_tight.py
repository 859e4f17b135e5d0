"""Interval rules are tight, take plain numbers as operands, and handle infinite ends in either order (issue #20).

The enclosure tests (`test_interval_exact.py`) show every rule is never too narrow; these show it is not needlessly
wide, so that mutants which only loosen a rule, or break a path no enclosure test reaches, are caught too (mutmut
survivors of `certroa/systems/interval.py`, benchmarks/mutation/survivors.md):
* each end within 16 ulps of the exact range (the rules round 1 or 4 ulps outward), except where the module
  docstring says the rule gives up on purpose (overflow, sin/cos/tan beyond 2^20, a tan pole within its pad);
* ranges of tanh, sin, cos inside [-1, 1];
* `Interval op number` and `number op Interval` (the `lift` path and the reflected operators);
* products with an infinite end are the same in either order;
* a non-degenerate exponent interval shared by every entry is not taken for a constant power;
* `x**0` is 1 of the operand's shape.
"""

import numpy as np
import pytest
from exact_reference import MP, exact_binary, exact_unary, full_mantissa, violations
from test_interval_exact import POWERS, UNARY, _unary_cases

from certroa.systems.interval import Interval

BIG = np.finfo(np.float64).max


def _wide_by(result, refs, lo, hi, name):
    """Indices where an end of `result` is more than 16 ulps outside the exact range, where the rule should be tight."""
    out = []
    for k, ref in enumerate(refs):
        if ref is None:
            continue
        a, b = float(ref[0]), float(ref[1])
        if not (np.isfinite(a) and np.isfinite(b)) or max(abs(a), abs(b)) >= BIG:
            continue  # unbounded or overflowed ranges: the rule keeps [max float, inf]
        if name in ("sin", "cos", "tan") and max(abs(lo[k]), abs(hi[k])) > 2.0**20:
            continue  # the documented trivial range beyond 2^20
        pad = 8 * np.spacing(max(abs(lo[k]), abs(hi[k]))) + 1e-15  # the pole-location pad of `Interval.tan`
        if name == "tan" and not np.isfinite(result.hi[k] - result.lo[k]) and 1 / max(abs(a), abs(b)) < 2 * pad:
            continue  # a pole within the pad of an end (|tan| ~ 1 / distance): reported unbounded on purpose
        slack_lo = 16 * np.spacing(abs(a)) + 1e-300
        slack_hi = 16 * np.spacing(abs(b)) + 1e-300
        if not (result.lo[k] >= a - slack_lo and result.hi[k] <= b + slack_hi):
            out.append(k)
    return out


@pytest.mark.parametrize("name", UNARY)
def test_unary_rule_is_tight(name, rng):
    lo, hi = _unary_cases(name, rng)
    R = getattr(Interval(lo, hi), name)()
    refs = [exact_unary(name, a, b) for a, b in zip(lo, hi, strict=True)]
    bad = _wide_by(R, refs, lo, hi, name)
    assert not bad, "; ".join(f"[{lo[k]!r}, {hi[k]!r}] -> [{R.lo[k]!r}, {R.hi[k]!r}], exact {refs[k]}" for k in bad[:4])
    if name in ("tanh", "sin", "cos"):
        ok = ~np.isnan(R.lo)
        assert np.all(R.lo[ok] >= -1.0) and np.all(R.hi[ok] <= 1.0)


@pytest.mark.parametrize("p", POWERS)
def test_constant_power_is_tight(p, rng):
    lo, hi = _unary_cases("pow", rng)
    R = Interval(lo, hi).pow(Interval(p))
    refs = [exact_unary("pow", a, b, p) for a, b in zip(lo, hi, strict=True)]
    assert not _wide_by(R, refs, lo, hi, "pow")
    assert R.lo.shape == lo.shape and R.lo.dtype == np.float64


def test_out_of_domain_is_float_nan():
    I = Interval(np.array([-1.0, 0.5]), np.array([2.0, 1.0]))
    for R in (I.sqrt(), I.log(), I.pow(Interval(2.5)), I.pow(Interval(np.array([0.5, 1.5]), np.array([1.0, 2.0])))):
        assert R.lo.dtype == R.hi.dtype == np.float64
        assert np.isnan(R.lo[0]) and np.isnan(R.hi[0]) and np.isfinite(R.lo[1]) and np.isfinite(R.hi[1])


def test_plain_numbers_as_operands(rng):
    a = full_mantissa(rng, 500)
    b = a + np.abs(full_mantissa(rng, 500))
    I = Interval(a, b)
    for s in (3.0, -0.7, 1e-20, np.float64(2.5)):
        arr = np.full(500, s)
        cases = {"+": (I + s, s + I, I + arr), "-": (I - s, None, I - arr), "*": (I * s, s * I, I * arr),
                 "/": (I / s, None, I / arr)}
        for op, results in cases.items():
            refs = [exact_binary(op, x, y, s, s) for x, y in zip(a, b, strict=True)]
            for R in (r for r in results if r is not None):
                assert violations(R.lo, R.hi, refs) == [] and R.lo.shape == (500,)
                assert not _wide_by(R, refs, a, b, op)
        refs = [exact_binary("-", s, s, x, y) for x, y in zip(a, b, strict=True)]
        assert violations((s - I).lo, (s - I).hi, refs) == []
        pos = Interval(np.minimum(np.abs(a), np.abs(b)) + 1e-3, np.maximum(np.abs(a), np.abs(b)) + 1e-3)
        refs = [exact_binary("/", s, s, x, y) for x, y in zip(pos.lo, pos.hi, strict=True)]
        assert violations((s / pos).lo, (s / pos).hi, refs) == []


def test_products_with_infinite_ends_in_either_order():
    inf = np.inf
    lo1, hi1 = np.array([3.0, -inf, 0.0, -2.0, 1.0]), np.array([inf, -1.0, 0.0, 3.0, 2.0])
    lo2, hi2 = np.array([1.0, 2.0, -inf, 1.0, -inf]), np.array([2.0, 3.0, inf, inf, -3.0])
    I, J = Interval(lo1, hi1), Interval(lo2, hi2)
    P, Q = I * J, J * I
    np.testing.assert_array_equal(P.lo, Q.lo)
    np.testing.assert_array_equal(P.hi, Q.hi)
    assert P.hi[0] == inf and 2.9 < P.lo[0] <= 3.0  # [3, inf] * [1, 2] = [3, inf]
    assert P.lo[1] == -inf and -2.0 <= P.hi[1] < -1.9  # [-inf, -1] * [2, 3] = [-inf, -2]
    assert -1e-300 <= P.lo[2] <= 0 <= P.hi[2] <= 1e-300  # {0} * R = {0}
    assert P.lo[3] == -inf and P.hi[3] == inf
    assert P.lo[4] == -inf and -3.0 <= P.hi[4] < -2.9  # [1, 2] * [-inf, -3] = [-inf, -3]


def test_a_shared_exponent_interval_is_not_a_constant_power():
    base = Interval(np.array([0.5, 1.5, 2.0]), np.array([0.8, 2.0, 3.0]))
    R = base.pow(Interval(np.full(3, 2.0), np.full(3, 3.0)))  # every entry has the exponent range [2, 3]
    for k in range(3):
        vals = [MP.power(MP.mpf(float(x)), MP.mpf(y)) for x in (base.lo[k], base.hi[k]) for y in (2.0, 3.0)]
        assert R.lo[k] <= min(vals) and R.hi[k] >= max(vals)
    S = Interval(2.0, 3.0).pow(Interval(np.full(4, 2.0)))  # a scalar base, a constant exponent of shape (4,)
    assert S.lo.shape == (4,) and np.all(S.lo <= 4.0) and np.all(S.hi >= 9.0)


def test_the_zeroth_power_is_one_of_the_operand_shape():
    """`x**0` is exactly 1 for every entry (also at 0 and for unbounded x), as a float array of x's shape."""
    x = Interval(np.array([[-2.0, 0.0, 3.0], [-np.inf, -1.0, 0.5]]), np.array([[1.0, 0.0, np.inf], [0.0, 2.0, 4.0]]))
    y = x.powi(0)
    assert y.lo.shape == y.hi.shape == (2, 3) and y.lo.dtype == y.hi.dtype == np.float64
    assert np.all(y.lo == 1.0) and np.all(y.hi == 1.0)


def test_reflected_subtraction_and_division_enclose_the_exact_results_tightly():
    """`a - X` and `a / X` with a plain number on the left (`__rsub__`, `__rtruediv__`), against Fractions."""
    from fractions import Fraction as Fr

    lo, hi = np.array([0.1, -3.7, 2.0, 1e-3]), np.array([0.3, -1.1, 2.0, 7.9])
    X = Interval(lo, hi)
    a = 2.5
    for got, exact in ((a - X, [(Fr(a) - Fr(h), Fr(a) - Fr(l)) for l, h in zip(lo, hi, strict=True)]),
                       (a / X, [(Fr(a) / Fr(h), Fr(a) / Fr(l)) for l, h in zip(lo, hi, strict=True)])):
        for i, (e_lo, e_hi) in enumerate(exact):
            assert Fr(float(got.lo[i])) <= e_lo and Fr(float(got.hi[i])) >= e_hi, i  # encloses
            ulp = Fr(float(np.spacing(max(abs(float(e_lo)), abs(float(e_hi))))))
            assert e_lo - Fr(float(got.lo[i])) <= 8 * ulp and Fr(float(got.hi[i])) - e_hi <= 8 * ulp, i  # tight


def test_hull_is_the_smallest_interval_holding_both():
    """`hull` takes the lower of the two lower ends and the higher of the two upper ends, exactly (no rounding)."""
    A = Interval(np.array([1.0, -5.0, 0.0]), np.array([2.0, -4.0, 3.0]))
    B = Interval(np.array([3.0, -6.0, 1.0]), np.array([4.0, -5.5, 2.0]))
    H = A.hull(B)
    np.testing.assert_array_equal(H.lo, [1.0, -6.0, 0.0])
    np.testing.assert_array_equal(H.hi, [4.0, -4.0, 3.0])
    P = A.hull(2.5)  # a plain number is a point interval
    np.testing.assert_array_equal(P.lo, [1.0, -5.0, 0.0])
    np.testing.assert_array_equal(P.hi, [2.5, 2.5, 3.0])
