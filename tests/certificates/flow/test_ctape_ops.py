"""The compiled interpreter's remaining operations (`ctape.py`): negation, `k - x`, `x / k` and `k x` with negative
constants, CasADi's reciprocal `1 / x` (OP_INV, also how `x**-k` is built) on intervals with and without 0, and
`x^y` with a variable exponent, against mpmath at 50 digits and against the numpy replay."""

import itertools
from fractions import Fraction

import casadi as ca
import numpy as np
import pytest

from certroa.certificates.flow import ctape
from certroa.certificates.flow.ckernel import OPS
from certroa.systems.tape import Tape

mpmath = pytest.importorskip("mpmath")

x = ca.SX.sym("x", 3)
EXPRS = [
    ca.exp(-(x[0] * x[1])) + (0.5 - ca.exp(x[2])),
    2.0 - x[1] * x[2] + x[0] / 3.0 + x[2] / -7.0 - 2.5 * x[1],
    1.0 / (2.0 + x[2]) + (1.5 + x[1]) ** -3,
    (2.0 + x[0]) ** x[1],
]
MP = [
    lambda a, b, c: mpmath.exp(-(a * b)) + (mpmath.mpf(0.5) - mpmath.exp(c)),
    lambda a, b, c: 2 - b * c + a / 3 + c / -7 - mpmath.mpf(2.5) * b,
    lambda a, b, c: 1 / (2 + c) + (mpmath.mpf(1.5) + b) ** -3,
    lambda a, b, c: (2 + a) ** b,
]


@pytest.fixture(scope="module")
def tape():
    return Tape(x, ca.vertcat(*EXPRS))


def test_the_expressions_use_the_operations_named(tape):
    (op, *_), _ = ctape.assemble(tape)
    used = {OPS[i] for i in op}
    assert {"NEG", "KSUBL", "KDIV", "KMUL", "RECIP", "LOG", "EXP"} <= used


@pytest.mark.parametrize("width", [0.0, 1e-7, 0.2])
def test_enclosures_contain_mpmath_values_and_match_the_replay(tape, width):
    mpmath.mp.dps = 50
    rng = np.random.default_rng(int(width * 1e7) + 3)
    c = rng.uniform(-0.4, 0.4, (30, 3))
    lo, hi = c - width * rng.random((30, 3)), c + width * rng.random((30, 3))
    clo, chi = ctape.CompiledTapes({"t": tape}).interval("t", lo, hi)
    for k in range(30):
        for p in [lo[k], hi[k], 0.5 * (lo[k] + hi[k]), np.where([1, 0, 1], lo[k], hi[k])] + list(
                rng.uniform(lo[k], hi[k], (4, 3))):
            args = [mpmath.mpf(float(v)) for v in p]
            for j, fn in enumerate(MP):
                assert mpmath.mpf(float(clo[k, j])) <= fn(*args) <= mpmath.mpf(float(chi[k, j])), (k, j)
    nlo, nhi = tape.interval(lo, hi)
    scale = np.maximum(np.abs(nlo), np.abs(nhi)) + (nhi - nlo)
    assert np.all(np.abs(clo - nlo) <= 1e-13 * scale) and np.all(np.abs(chi - nhi) <= 1e-13 * scale)


def test_a_reciprocal_of_an_interval_holding_zero_is_unbounded():
    """`1 / [c, d]` with `c <= 0 <= d` is `[-inf, inf]` (as `Interval.reciprocal`), an end at 0 included."""
    t = Tape(x, ca.vertcat(1.0 / x[0], 1.0 / x[1], 1.0 / x[2]))
    lo, hi = np.array([[-0.5, 0.0, -0.25]]), np.array([[0.5, 0.25, 0.0]])
    clo, chi = ctape.CompiledTapes({"t": t}).interval("t", lo, hi)
    assert np.all(clo == -np.inf) and np.all(chi == np.inf)


# one operation each, with the exact range over the box from its endpoints (+ - * / are monotone or bilinear there)
ARITH = {
    "ADD": (lambda a, b: a + b, lambda p, q: p + q),
    "SUB": (lambda a, b: a - b, lambda p, q: p - q),
    "MUL": (lambda a, b: a * b, lambda p, q: p * q),
    "DIV": (lambda a, b: a / (3.0 + b), lambda p, q: p / (3 + q)),
    "KADD": (lambda a, b: a + 0.1, lambda p, q: p + Fraction(0.1)),
    "KSUBL": (lambda a, b: 0.3 - a, lambda p, q: Fraction(0.3) - p),
    "KSUBR": (lambda a, b: a - 0.7, lambda p, q: p - Fraction(0.7)),
    "KMUL": (lambda a, b: -1.3 * a, lambda p, q: Fraction(-1.3) * p),
    "KDIV": (lambda a, b: a / -3.0, lambda p, q: p / -3),
    "TWICE": (lambda a, b: a + a, lambda p, q: 2 * p),
    "RECIP": (lambda a, b: 1.0 / (3.0 + b), lambda p, q: 1 / (3 + q)),
}


@pytest.mark.parametrize("name", sorted(ARITH))
def test_each_arithmetic_operation_encloses_the_exact_range(name):
    """Exact rationals (Fraction) of every endpoint combination: the compiled bounds hold the exact range, on point
    boxes and narrow ones whose float results are inexact (an operation without its outward step fails here)."""
    fx, fq = ARITH[name]
    (op, *_), _ = ctape.assemble(Tape(x, fx(x[0], x[1])))
    assert name in {OPS[i] for i in op}
    rng = np.random.default_rng(len(name))
    c = rng.normal(size=(200, 3)) * 10.0 ** rng.integers(-3, 3, (200, 1))
    c[:, 1] = rng.uniform(-1.0, 1.0, 200)                          # keeps 3 + b away from 0
    w = np.where(rng.random((200, 1)) < 0.5, 0.0, 1e-6 * rng.random((200, 3)) * np.abs(c))
    lo, hi = c - w, c + w
    clo, chi = ctape.CompiledTapes({"t": Tape(x, fx(x[0], x[1]))}).interval("t", lo, hi)
    for k in range(200):
        vals = [fq(Fraction(float(p)), Fraction(float(q)))
                for p, q in itertools.product((lo[k, 0], hi[k, 0]), (lo[k, 1], hi[k, 1]))]
        assert Fraction(float(clo[k, 0])) <= min(vals) and max(vals) <= Fraction(float(chi[k, 0])), (name, k)


def test_square_encloses_the_exact_range():
    t = Tape(x, x[0] ** 2)
    (op, *_), _ = ctape.assemble(t)
    assert "SQ" in {OPS[i] for i in op}
    rng = np.random.default_rng(5)
    c = rng.normal(size=(200, 3)) * 10.0 ** rng.integers(-3, 3, (200, 1))
    w = np.where(rng.random((200, 1)) < 0.3, 0.0, rng.random((200, 3)) * np.abs(c))   # some straddle 0
    lo, hi = c - w, c + w
    clo, chi = ctape.CompiledTapes({"t": t}).interval("t", lo, hi)
    for k in range(200):
        a, b = Fraction(float(lo[k, 0])), Fraction(float(hi[k, 0]))
        low = 0 if a <= 0 <= b else min(a * a, b * b)
        assert Fraction(float(clo[k, 0])) <= low and max(a * a, b * b) <= Fraction(float(chi[k, 0]))


y = ca.SX.sym("y", 3)
m = mpmath
# sin / cos pairs the assembler may fuse into one SINCOS, each with its exact value; the slot layouts (checked on
# Tape.code) are: cos before sin; a sin whose cos partner has another argument; sin writing over its own argument;
# the argument's slot rewritten right after the sin; CasADi's duplicate sin (cos) nodes of one argument; a cos of
# another argument writing into the sin's argument slot
FUSION = [
    (ca.vertcat(ca.cos(y[0]), ca.sin(y[0])), lambda a, b, c: [m.cos(a), m.sin(a)]),
    (ca.vertcat(ca.sin(y[0]), ca.cos(y[1]), y[0]), lambda a, b, c: [m.sin(a), m.cos(b), a]),
    (ca.cos(ca.sin(y[0])), lambda a, b, c: [m.cos(m.sin(a))]),
    (ca.sin(y[0]) * ca.cos(y[0] * y[0]), lambda a, b, c: [m.sin(a) * m.cos(a * a)]),
    (ca.sin(y[0]) + ca.cos(y[0] * y[1]), lambda a, b, c: [m.sin(a) + m.cos(a * b)]),
    (ca.vertcat(ca.sin(y[0]), ca.sin(y[0]) * ca.cos(y[0]) + y[0]), lambda a, b, c: [m.sin(a), m.sin(a) * m.cos(a) + a]),
    (ca.vertcat(ca.cos(y[0]), ca.cos(y[0]) * ca.sin(y[0]) + y[0]), lambda a, b, c: [m.cos(a), m.cos(a) * m.sin(a) + a]),
    (ca.vertcat(ca.sin(y[0]), y[2] * y[0], ca.cos(y[1]) * y[1]), lambda a, b, c: [m.sin(a), c * a, m.cos(b) * b]),
]


@pytest.mark.parametrize("case", range(len(FUSION)))
def test_fused_sin_cos_give_each_operation_its_own_value(case):
    expr, exact = FUSION[case]
    tapes = ctape.CompiledTapes({"f": Tape(y, expr)})
    P = np.random.default_rng(case).uniform(-2.0, 2.0, (16, 3))
    lo, hi = tapes.interval("f", P, P + 1e-6)
    lo, hi = lo.reshape(len(P), -1), hi.reshape(len(P), -1)
    with mpmath.workdps(50):
        for p, l_, h_ in zip(P, lo, hi, strict=True):
            for corner in itertools.product(*[(c, c + 1e-6) for c in p]):
                v = exact(*(mpmath.mpf(float(c)) for c in corner))
                assert all(l <= e <= h for l, e, h in zip(l_, v, h_, strict=True)), (case, corner, l_, h_)


@pytest.mark.parametrize("k", [0, 1, 3, 4, -3, -4, 64, 65, 2.5])
def test_constant_powers_the_assembler_specialises(k):
    """CasADi expands integer powers when it builds x**k, so the assembler's integer branch (POWI, RECIP) is reached
    here by setting the constant of a built `x**2.5` (OP_CONSTPOW) to k; enclosures against mpmath."""
    tape = Tape(y[:1], y[0] ** 2.5)
    assert [c[0] for c in tape.code] == [ca.OP_INPUT, ca.OP_CONST, ca.OP_CONSTPOW, ca.OP_OUTPUT]
    tape.code = [(op, i, o, float(k) if op == ca.OP_CONST else c) for op, i, o, c in tape.code]
    lo = np.array([[-1.5], [-0.75], [0.5], [1.25], [0.9]])
    hi = lo + np.array([[0.5], [0.0], [0.25], [0.0], [0.2]])
    if k != round(k) or abs(k) > 64:  # exp(k log x): x > 0 only (log's domain, as Interval.pow)
        lo, hi = lo[2:], hi[2:]
    tapes = ctape.CompiledTapes({"f": tape})
    for bl, bh in ((lo, hi), (lo[::-1], hi[::-1])):  # twice: a program that skips its input reads stale slots
        elo, ehi = tapes.interval("f", bl, bh)
        assert np.isfinite(elo).all() and np.isfinite(ehi).all()  # no box holds 0: every x**k is bounded on it
        with mpmath.workdps(50):
            for a, b, l_, h_ in zip(bl[:, 0], bh[:, 0], elo.ravel(), ehi.ravel(), strict=True):
                for t in np.linspace(a, b, 7):
                    assert l_ <= mpmath.mpf(float(t)) ** k <= h_, (k, a, b, l_, h_)


def test_boxes_of_other_dtypes_are_read_as_float64_and_bad_shapes_refused():
    tapes = ctape.CompiledTapes({"f": Tape(y[:2], y[0] * y[1] + 1.0)})
    lo, hi = np.array([[1, -2], [3, 4]]), np.array([[2, -1], [3, 5]])
    ref = tapes.interval("f", lo.astype(float), hi.astype(float))
    for dtype in (np.int64, np.float32):
        got = tapes.interval("f", lo.astype(dtype), hi.astype(dtype))
        np.testing.assert_array_equal(got, ref)
    assert ref[0][0] <= -3.0 and 0.0 <= ref[1][0] and ref[0][1] <= 13.0 and 16.0 <= ref[1][1]
    with pytest.raises(ValueError):
        tapes.interval("f", np.zeros((2, 3)), np.zeros((2, 3)))


@pytest.mark.parametrize("op", ["sqrt", "log", "pow2.5"])
def test_no_bound_where_the_box_leaves_the_domain(op):
    """sqrt, log and x**2.5 are undefined for x < 0 (log also at 0): the compiled kernel gives no bound there
    (NaN, read back as [-inf, inf]), as `Interval.sqrt` / `log` / `pow` do, never a finite enclosure of the part
    of the box inside the domain (which would let a flow enclosure pass through states where f is undefined)."""
    expr = {"sqrt": ca.sqrt(y[0]), "log": ca.log(y[0]), "pow2.5": y[0] ** 2.5}[op]
    tape = Tape(y[:1], expr)
    lo, hi = np.array([[-1.5], [-0.5], [0.5]]), np.array([[-1.25], [0.25], [0.75]])
    elo, ehi = ctape.CompiledTapes({"f": tape}).interval("f", lo, hi)
    nlo, nhi = tape.interval(lo, hi)
    assert np.all(np.isnan(nlo[:2])) and np.all(np.isnan(nhi[:2]))  # the numpy backend refuses both boxes
    assert np.all(~(np.isfinite(elo[:2]) & np.isfinite(ehi[:2])))   # no finite enclosure from the C kernel
    assert np.isfinite(elo[2, 0]) and elo[2, 0] <= nlo[2, 0] + 1e-15 and ehi[2, 0] >= nhi[2, 0] - 1e-15
