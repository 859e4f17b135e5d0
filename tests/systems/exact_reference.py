"""Exact ranges of the interval rules, to check enclosures against (test-only helper).

* `+ - * /`, `sq` and small integer powers: `fractions.Fraction`, exact on float inputs (finite ends only).
* every other operation: mpmath at 256 bits on the exact float ends (`mpf(float)` is exact).  A 256-bit value
  cannot sit on the wrong side of an outward-rounded float end (the ends move >= 1 ulp, 2^-53 relative), and
  the values that are floats exactly (exp(0), sqrt(4), sin(0)...) come out exact in mpmath too.

`exact_unary(name, a, b, p)` returns `(lo, hi)` of the exact range over `[a, b]`, or `None` when the rule must
refuse (part of `[a, b]` lies outside the function's real domain: sqrt/log of <= 0, non-integer power of a
negative number; NaN is the only acceptable answer there).  Poles (tan, 1/x, negative integer powers) give
unbounded ranges, which only an unbounded enclosure covers.  `violations(I, ref)` lists the indices where the
enclosure `I` misses the reference.
"""

from __future__ import annotations

from fractions import Fraction

import mpmath
import numpy as np

MP = mpmath.MPContext()
MP.prec = 256
INF = float("inf")


def _mp(x: float):
    return MP.mpf(float(x))


def exact_binary(op: str, a: float, b: float, c: float, d: float):
    """Exact range of `[a, b] op [c, d]` (finite float ends), as Fractions; `/` needs 0 outside `[c, d]`."""
    A = [Fraction(a), Fraction(b)]
    C = [Fraction(c), Fraction(d)]
    if op == "+":
        return A[0] + C[0], A[1] + C[1]
    if op == "-":
        return A[0] - C[1], A[1] - C[0]
    if op == "*":
        p = [x * y for x in A for y in C]
    elif op == "/":
        assert not (c <= 0 <= d)
        p = [x / y for x in A for y in C]
    else:
        raise ValueError(op)
    return min(p), max(p)


def _pole_inside(a: float, b: float, offset, period) -> bool:
    """True when some `offset + k period` lies in `[a, b]` (exact, 256 bits)."""
    k = MP.ceil((_mp(a) - offset) / period)
    return offset + k * period <= _mp(b)


def _periodic(fn, a, b, peak, trough):
    if not (np.isfinite(a) and np.isfinite(b)) or _mp(b) - _mp(a) >= 2 * MP.pi:
        return _mp(-1), _mp(1)
    vals = [fn(_mp(a)), fn(_mp(b))]
    lo, hi = min(vals), max(vals)
    if _pole_inside(a, b, peak, 2 * MP.pi):
        hi = _mp(1)
    if _pole_inside(a, b, trough, 2 * MP.pi):
        lo = _mp(-1)
    return lo, hi


def _monotone(fn, a, b):
    return fn(_mp(a)), fn(_mp(b))


def _power(x, p: float):
    """x**p in mpmath for an exact float (or infinite) x; integer p as an int (negative bases allowed);
    `0**p = +inf` for p < 0 (a pole at an end of the interval: the range is unbounded above)."""
    if x == 0 and p < 0:
        return _mp(INF)
    if p == np.floor(p):
        return MP.power(x, int(p))
    return MP.power(x, _mp(p))


def _pow_range(a: float, b: float, p: float):
    """Exact range of `x**p` on `[a, b]`, None where it must be refused (module docstring)."""
    if p == 0:
        return _mp(1), _mp(1)
    integer = p == np.floor(p)
    if not integer and a < 0:
        return None
    if integer and p < 0 and a <= 0 <= b:
        return _mp(-INF), _mp(INF)  # a pole inside
    pts = [_mp(a), _mp(b)] + ([_mp(0)] if a < 0 < b else [])
    vals = [_power(x, p) for x in pts]
    return min(vals), max(vals)


def exact_unary(name: str, a: float, b: float, p: float | None = None):
    """Exact `(lo, hi)` of `name` over `[a, b]` (mpmath values, +-inf allowed), or None (must refuse)."""
    if name == "exp":
        return _monotone(MP.exp, a, b)
    if name == "log":
        return None if not a > 0 else _monotone(MP.log, a, b)
    if name == "sqrt":
        return None if not a >= 0 else _monotone(MP.sqrt, a, b)
    if name == "tanh":
        return _monotone(MP.tanh, a, b)
    if name == "atan":
        return _monotone(MP.atan, a, b)
    if name == "sin":
        return _periodic(MP.sin, a, b, MP.pi / 2, -MP.pi / 2)
    if name == "cos":
        return _periodic(MP.cos, a, b, _mp(0), MP.pi)
    if name == "tan":
        if not (np.isfinite(a) and np.isfinite(b)) or _pole_inside(a, b, MP.pi / 2, MP.pi):
            return _mp(-INF), _mp(INF)
        return _monotone(MP.tan, a, b)
    if name == "fabs":
        lo = _mp(0) if a <= 0 <= b else min(abs(_mp(a)), abs(_mp(b)))
        return lo, max(abs(_mp(a)), abs(_mp(b)))
    if name == "sign":
        return _mp(np.sign(a)), _mp(np.sign(b))
    if name == "sq":
        return _pow_range(a, b, 2.0)
    if name == "reciprocal":
        return _pow_range(a, b, -1.0)
    if name == "pow":
        return _pow_range(a, b, p)
    raise ValueError(name)


def violations(lo: np.ndarray, hi: np.ndarray, refs: list) -> list[int]:
    """Indices k where `[lo_k, hi_k]` does not enclose `refs[k]` (a `(lo, hi)` pair), or is not NaN where
    `refs[k]` is None (the rule must refuse)."""
    bad = []
    for k, ref in enumerate(refs):
        a, b = float(lo[k]), float(hi[k])
        if ref is None:
            if not (np.isnan(a) and np.isnan(b)):
                bad.append(k)
        elif not (a <= ref[0] and b >= ref[1]):  # NaN fails both comparisons
            bad.append(k)
    return bad


def full_mantissa(rng: np.random.Generator, m: int, emin: int = -40, emax: int = 40) -> np.ndarray:
    """`m` floats with random 52-bit mantissas, random signs and exponents in `[emin, emax]`: sums and
    products of such numbers are almost never exact, so a missing outward rounding shows."""
    mant = 1.0 + rng.integers(0, 2**52, m) / 2.0**52
    return np.ldexp(mant, rng.integers(emin, emax + 1, m)) * rng.choice([-1.0, 1.0], m)
