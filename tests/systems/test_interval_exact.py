"""Every interval rule the tapes use encloses the exact range (Fraction / mpmath at 256 bits, `exact_reference`).

The inputs are chosen so that float round-off matters: full 52-bit mantissas (sums and products are almost never
exact), tiny and subnormal ends, ends near overflow, intervals straddling zero, degenerate point intervals, and
ends within a few ulps of branch points, poles and multiples of pi/2.  `test_missing_outward_rounding_is_caught`
shows that these references fail when the outward rounding of `+ - *` is removed (the float-sample tests in
`test_interval.py` cannot: they round the same way as the code under test).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from exact_reference import MP, exact_binary, exact_unary, full_mantissa, violations
from hypothesis import given, settings
from hypothesis import strategies as st

from certroa.systems.interval import Interval
from certroa.systems.tape import Tape, interval_ops, numpy_ops, torch_ops

BIG = np.finfo(np.float64).max
TINY = 5e-324
det = settings(derandomize=True, database=None, deadline=None, max_examples=300)


def _random_pairs(rng, m, emin=-40, emax=40):
    a, b = full_mantissa(rng, m, emin, emax), full_mantissa(rng, m, emin, emax)
    return np.minimum(a, b), np.maximum(a, b)


def _edge_values():
    pos = [0.0, TINY, 1e-310, 2.2250738585072014e-308, 1e-300, 1e-16, 0.1, 0.5, np.nextafter(1.0, 0), 1.0,
           np.nextafter(1.0, 2), 2.0, 3.0, 10.0, 18.5, 100.0, 709.78, 710.0, 1e15, 2.0**20, 2.0**20 + 1, 1e300,
           BIG, np.inf]
    return sorted(set(pos + [-v for v in pos]) | {-0.0})


def _edge_pairs():
    v = _edge_values()
    pairs = [(x, x) for x in v if np.isfinite(x)]
    pairs += [(v[i], v[j]) for i in range(len(v)) for j in range(i + 1, len(v)) if (i * 7 + j * 3) % 4 == 0]
    return pairs


def _near_multiples_of_half_pi():
    """Ends at, and a few ulps around, the doubles nearest k pi/2 (small and large k)."""
    out = []
    for k in list(range(-9, 10)) + [1001, -4097, 65537, 654321]:
        c = float(k * MP.pi / 2)
        for lo, hi in ((c, c), (np.nextafter(c, -np.inf), np.nextafter(c, np.inf)), (c - 1e-9, c), (c, c + 1e-9),
                       (c - 2e-15 * max(1.0, abs(c)), c), (c - 1.0, c + 1e-12)):
            out.append((lo, hi))
    return out


def _near_branch_points():
    return [(0.0, 1.0), (-0.0, 1.0), (TINY, 1e-300), (-TINY, 1.0), (-1.0, -0.5), (1.0, 1.0), (TINY, TINY),
            (np.nextafter(1.0, 0), np.nextafter(1.0, 2)), (0.0, 0.0), (-1e-300, 0.0), (1e-300, np.inf)]


def _unary_cases(name, rng):
    pairs = _edge_pairs() + _near_branch_points()
    if name in ("sin", "cos", "tan"):
        pairs += _near_multiples_of_half_pi()
    lo, hi = _random_pairs(rng, 400, -30, 8)
    pairs += list(zip(lo, hi, strict=True))
    return np.array([p[0] for p in pairs], float), np.array([p[1] for p in pairs], float)


def _check_unary(name, lo, hi, result, p=None):
    refs = [exact_unary(name, a, b, p) for a, b in zip(lo, hi, strict=True)]
    bad = violations(result.lo, result.hi, refs)
    assert not bad, f"{name}{'' if p is None else f'(p={p})'}: " + "; ".join(
        f"[{lo[k]!r}, {hi[k]!r}] -> [{result.lo[k]!r}, {result.hi[k]!r}], exact {refs[k]}" for k in bad[:5])


# -- + - * / against Fraction ------------------------------------------------------------------------------------
def _binary(I, J, op):
    return {"+": lambda: I + J, "-": lambda: I - J, "*": lambda: I * J, "/": lambda: I / J}[op]()


def _binary_violations(op, a, b, c, d, cls_ops=None):
    R = (cls_ops or _binary)(Interval(a, b), Interval(c, d), op)
    refs = [exact_binary(op, *t) for t in zip(a, b, c, d, strict=True)]
    return violations(R.lo, R.hi, refs)


@pytest.mark.parametrize("op", ["+", "-", "*", "/"])
@pytest.mark.parametrize("scale", [(-40, 40), (-1074, -1000), (960, 1023)], ids=["normal", "tiny", "huge"])
def test_arithmetic_encloses_the_exact_range(op, scale, rng):
    a, b = _random_pairs(rng, 3000, *scale)
    c, d = _random_pairs(rng, 3000, *scale)
    if op == "/":
        keep = ~((c <= 0) & (d >= 0))
        a, b, c, d = a[keep], b[keep], c[keep], d[keep]
    assert _binary_violations(op, a, b, c, d) == []


@det
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=4, max_size=4), st.sampled_from("+-*/"))
def test_arithmetic_encloses_the_exact_range_hypothesis(ends, op):
    a, b = sorted(ends[:2])
    c, d = sorted(ends[2:])
    if op == "/" and c <= 0 <= d:
        return
    assert _binary_violations(op, *(np.array([v]) for v in (a, b, c, d))) == []


def test_products_with_infinite_ends_and_nan():
    """0 * inf is 0; an overflowed finite product keeps a finite far end; a NaN factor gives NaN (issue #14)."""
    p = Interval(np.array([0.0, 1.0, -2.0]), np.array([0.0, 2.0, 3.0])) * Interval(
        np.array([-np.inf, 3.0, -np.inf]), np.array([np.inf, np.inf, np.inf]))
    assert -TINY <= p.lo[0] <= 0 <= p.hi[0] <= TINY  # [0, 0] * [-inf, inf] = {0}
    assert np.nextafter(3.0, 0) <= p.lo[1] <= 3.0 and p.hi[1] == np.inf  # [1, 2] * [3, inf] = [3, inf]
    assert p.lo[2] == -np.inf and p.hi[2] == np.inf
    q = Interval(BIG, BIG) * Interval(2.0, 2.0)
    assert q.lo == BIG and q.hi == np.inf
    s = Interval(BIG, BIG) + Interval(BIG, BIG)
    assert s.lo == BIG and s.hi == np.inf
    n = Interval(np.array([np.nan, 1.0]), np.array([np.nan, 2.0])) * Interval(0.0, 1.0)
    assert np.isnan(n.lo[0]) and np.isnan(n.hi[0]) and -TINY <= n.lo[1] <= 0.0


def _unrounded(I, J, op):
    """The mutant: `+ - *` as plain float arithmetic (round to nearest), no outward step."""
    if op == "+":
        return Interval(I.lo + J.lo, I.hi + J.hi)
    if op == "-":
        return Interval(I.lo - J.hi, I.hi - J.lo)
    p = np.stack([I.lo * J.lo, I.lo * J.hi, I.hi * J.lo, I.hi * J.hi])
    return Interval(p.min(0), p.max(0))


@pytest.mark.parametrize("op", ["+", "-", "*"])
def test_missing_outward_rounding_is_caught(op, rng):
    a, b = _random_pairs(rng, 3000)
    c, d = _random_pairs(rng, 3000)
    assert len(_binary_violations(op, a, b, c, d, cls_ops=_unrounded)) > 100


# -- elementary functions against mpmath -----------------------------------------------------------------------------
UNARY = ["exp", "log", "sqrt", "tanh", "atan", "sin", "cos", "tan", "fabs", "sign", "sq", "reciprocal"]


@pytest.mark.parametrize("name", UNARY)
def test_unary_rule_encloses_the_exact_range(name, rng):
    lo, hi = _unary_cases(name, rng)
    _check_unary(name, lo, hi, getattr(Interval(lo, hi), name)())


POWERS = [0.0, 1.0, 3.0, 4.0, 5.0, 7.0, -1.0, -2.0, -3.0, 2.5, -0.5, 1.0 / 3.0, 1e-3, 1e20, 2.0**40 + 1]


@pytest.mark.parametrize("p", POWERS)
def test_constant_power_encloses_the_exact_range(p, rng):
    lo, hi = _unary_cases("pow", rng)
    _check_unary("pow", lo, hi, Interval(lo, hi).pow(Interval(p)), p)


@det
@given(st.floats(-1e6, 1e6), st.floats(0, 1e3), st.sampled_from(UNARY))
def test_unary_rule_encloses_the_exact_range_hypothesis(a, width, name):
    lo, hi = np.array([a]), np.array([a + width])
    _check_unary(name, lo, hi, getattr(Interval(lo, hi), name)())


def test_trig_at_huge_arguments_is_trivial():
    I = Interval(np.array([1e7, 1e300, -np.inf]), np.array([1e7, 1e300, 0.0]))
    for J in (I.sin(), I.cos()):
        assert np.all(J.lo == -1) and np.all(J.hi == 1)
    assert np.all(I.tan().lo == -np.inf) and np.all(I.tan().hi == np.inf)


# -- the tape: every supported operation, replayed as the verifier replays it ---------------------------------------
def test_every_supported_operation_has_an_interval_rule():
    assert set(numpy_ops()) == set(interval_ops()) == set(torch_ops())
    assert ca.OP_TAN in interval_ops()


_X = ca.SX.sym("x", 2)
TAPE_UNARY = {  # expression, op code it must compile to, reference name, exponent
    "sin": (ca.sin(_X[0]), ca.OP_SIN, None), "cos": (ca.cos(_X[0]), ca.OP_COS, None),
    "tan": (ca.tan(_X[0]), ca.OP_TAN, None), "exp": (ca.exp(_X[0]), ca.OP_EXP, None),
    "log": (ca.log(_X[0]), ca.OP_LOG, None), "sqrt": (ca.sqrt(_X[0]), ca.OP_SQRT, None),
    "tanh": (ca.tanh(_X[0]), ca.OP_TANH, None), "atan": (ca.atan(_X[0]), ca.OP_ATAN, None),
    "fabs": (ca.fabs(_X[0]), ca.OP_FABS, None), "sign": (ca.sign(_X[0]), ca.OP_SIGN, None),
    "sq": (_X[0] ** 2, ca.OP_SQ, None), "reciprocal": (1 / _X[0], ca.OP_INV, None),
    "pow": (_X[0] ** 2.5, ca.OP_CONSTPOW, 2.5),
}


@pytest.mark.parametrize("name", sorted(TAPE_UNARY))
def test_tape_replay_encloses_the_exact_range(name, rng):
    expr, code, p = TAPE_UNARY[name]
    tape = Tape(_X, expr)
    assert code in tape.ops
    lo, hi = _unary_cases(name, rng)
    L, H = np.stack([lo, np.zeros_like(lo)], 1), np.stack([hi, np.zeros_like(hi)], 1)
    olo, ohi = tape.interval(L, H)
    _check_unary(name, lo, hi, Interval(olo[:, 0], ohi[:, 0]), p)


@pytest.mark.parametrize("op, expr, code", [("+", _X[0] + _X[1], ca.OP_ADD), ("-", _X[0] - _X[1], ca.OP_SUB),
                                            ("*", _X[0] * _X[1], ca.OP_MUL), ("/", _X[0] / _X[1], ca.OP_DIV)])
def test_tape_replay_of_arithmetic_encloses_the_exact_range(op, expr, code, rng):
    tape = Tape(_X, expr)
    assert code in tape.ops
    a, b = _random_pairs(rng, 2000)
    c, d = _random_pairs(rng, 2000)
    if op == "/":
        keep = ~((c <= 0) & (d >= 0))
        a, b, c, d = a[keep], b[keep], c[keep], d[keep]
    olo, ohi = tape.interval(np.stack([a, c], 1), np.stack([b, d], 1))
    refs = [exact_binary(op, *t) for t in zip(a, b, c, d, strict=True)]
    assert violations(olo[:, 0], ohi[:, 0], refs) == []


def test_tape_replay_of_twice_neg_and_variable_power(rng):
    a, b = _random_pairs(rng, 500, -20, 5)
    for expr, code, scale in ((2 * _X[0], ca.OP_TWICE, 2), (-_X[0], ca.OP_NEG, -1)):
        tape = Tape(_X, expr)
        assert code in tape.ops
        olo, ohi = tape.interval(np.stack([a, a], 1), np.stack([b, b], 1))
        refs = [exact_binary("*", x, y, scale, scale) for x, y in zip(a, b, strict=True)]
        assert violations(olo[:, 0], ohi[:, 0], refs) == []
    tape = Tape(_X, _X[0] ** _X[1])
    assert ca.OP_POW in tape.ops
    base_lo, base_hi = np.abs(a), np.abs(a) + np.abs(b - a)
    base_lo[:50] = -base_lo[:50]  # part of the base below 0: must refuse
    e_lo, e_hi = np.sort(rng.uniform(-3, 3, (2, 500)), axis=0)
    olo, ohi = tape.interval(np.stack([base_lo, e_lo], 1), np.stack([base_hi, e_hi], 1))
    refs = []
    for x0, x1, y0, y1 in zip(base_lo, base_hi, e_lo, e_hi, strict=True):
        if not x0 > 0:
            refs.append(None)
            continue
        v = [MP.power(MP.mpf(x), MP.mpf(y)) for x in (x0, x1) for y in (y0, y1)]  # monotone in each argument
        refs.append((min(v), max(v)))
    assert violations(olo[:, 0], ohi[:, 0], refs) == []
