"""Batched interval arithmetic with outward rounding, for rigorous bounds of CasADi expressions.

An `Interval` holds two float64 arrays `lo <= hi` of the same shape (typically `(m,)`, one entry per
cell of a verification grid).  Every operation returns an enclosure of the exact real range: the
floating-point result is widened outward by a few ulps (`np.spacing`) so round-off can never make a
bound optimistic.  No sampling is involved anywhere.

Rules that keep every enclosure sound (each is checked against exact arithmetic in the tests):

* `+ - *` are correctly rounded by IEEE 754, so 1 ulp outward suffices; a finite real whose float result
  overflowed is held as `[max_float, inf]` / `[-inf, -max_float]` (`_down` never returns +inf, `_up` never -inf).
* `0 * inf` is 0 (an infinite end means "unbounded", and 0 times any real is 0); every other NaN propagates.
* The transcendental functions are taken 4 ulps outward: numpy documents (and tests) at most 1 ulp of error for
  float64 sin, cos, tan, exp, log, arctan and 2 ulps for tanh (`numpy/_core/tests/data/umath-validation-set-*`);
  float64 `pow` is libm's (< 1 ulp in glibc); `sqrt` is correctly rounded.
* Outside a function's real domain (sqrt, log, or a non-integer power of a negative number) the model is undefined,
  so there is no bound: the result is NaN wherever any part of the argument leaves the domain.  NaN means "no
  bound" everywhere in certroa, and every consumer refuses it (`bound < 0` is False for NaN).
* sin, cos and tan: the location of peaks and poles is padded by 8 ulps of the argument; arguments beyond
  `2^20` in magnitude (or infinite) give the trivial range `[-1, 1]` (tan: unbounded).
* Constants are the float64 numbers in the CasADi graph: the model *is* the graph with those constants (the
  oracle integrates the same numbers), so a constant enters as a point interval.

Why by hand: the interval packages on PyPI (e.g. `mpmath.iv`, `pyinterval`) work on scalars, one
interval at a time; certroa bounds 10^5-10^6 cells per verifier call and needs vectorised numpy.
"""

from __future__ import annotations

import numpy as np

_TWO_PI = 2.0 * np.pi
_HALF_PI = 0.5 * np.pi
_BIG = np.finfo(np.float64).max
_ULPS = 4  # outward rounding of the transcendental functions (module docstring)
_PERIODIC_MAX = 2.0**20  # beyond this argument size sin/cos/tan give their trivial ranges


def round_down(v: np.ndarray, ulps: int = 1) -> np.ndarray:
    """v moved `ulps` units in the last place toward -inf (-inf and NaN unchanged; +inf, the float result of a
    finite real that overflowed, becomes the largest float, a valid lower bound of that real)."""
    v = np.asarray(v, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        out = v - ulps * np.spacing(np.abs(v))
    out = np.where(np.isfinite(v), out, v)
    return np.where(out == np.inf, _BIG, out)


def round_up(v: np.ndarray, ulps: int = 1) -> np.ndarray:
    """v moved `ulps` units in the last place toward +inf (+inf and NaN unchanged; -inf becomes -max float)."""
    v = np.asarray(v, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        out = v + ulps * np.spacing(np.abs(v))
    out = np.where(np.isfinite(v), out, v)
    return np.where(out == -np.inf, -_BIG, out)


def _nan_where(bad: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.where(bad, np.nan, v)


_down, _up = round_down, round_up  # short names for the formulas below


class Interval:
    """Closed interval `[lo, hi]`, elementwise over numpy arrays.

    Args:
        lo, hi: arrays (or scalars) of the same broadcastable shape with `lo <= hi`.
    """

    __slots__ = ("lo", "hi")
    __array_priority__ = 1000  # make `ndarray + Interval` defer to Interval

    def __init__(self, lo, hi=None):
        lo = np.asarray(lo, dtype=np.float64)
        hi = lo if hi is None else np.asarray(hi, dtype=np.float64)
        self.lo, self.hi = np.broadcast_arrays(lo, hi)

    # -- helpers -----------------------------------------------------------------------------
    @staticmethod
    def lift(v) -> "Interval":
        return v if isinstance(v, Interval) else Interval(v, v)

    @property
    def mag(self) -> np.ndarray:
        """max |x| over the interval."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))

    def contains_zero(self) -> np.ndarray:
        return (self.lo <= 0.0) & (self.hi >= 0.0)

    def __repr__(self) -> str:
        return f"Interval(lo={self.lo!r}, hi={self.hi!r})"

    # -- arithmetic ----------------------------------------------------------------------------
    def __add__(self, o):
        o = Interval.lift(o)
        with np.errstate(invalid="ignore", over="ignore"):
            return Interval(_down(self.lo + o.lo), _up(self.hi + o.hi))

    __radd__ = __add__

    def __sub__(self, o):
        o = Interval.lift(o)
        with np.errstate(invalid="ignore", over="ignore"):
            return Interval(_down(self.lo - o.hi), _up(self.hi - o.lo))

    def __rsub__(self, o):
        return Interval.lift(o) - self

    def __neg__(self):
        return Interval(-self.hi, -self.lo)

    def __mul__(self, o):
        o = Interval.lift(o)
        pairs = ((self.lo, o.lo), (self.lo, o.hi), (self.hi, o.lo), (self.hi, o.hi))
        with np.errstate(invalid="ignore", over="ignore"):
            p = np.stack([a * b for a, b in pairs])
        # 0 * inf is 0 (an infinite end stands for unbounded reals, and 0 times any real is 0); any other NaN
        # (a NaN factor) propagates, so the product carries "no bound"
        zero_inf = np.stack([((a == 0) & np.isinf(b)) | (np.isinf(a) & (b == 0)) for a, b in pairs])
        p = np.where(zero_inf, 0.0, p)
        return Interval(_down(p.min(axis=0)), _up(p.max(axis=0)))

    __rmul__ = __mul__

    def reciprocal(self):
        bad = self.contains_zero()
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            lo = np.where(bad, -np.inf, _down(1.0 / self.hi))
            hi = np.where(bad, np.inf, _up(1.0 / self.lo))
        # 1/x overflowing to +-inf for a tiny |x|: `_down` / `_up` keep the far end at the largest float
        return Interval(lo, hi)

    def __truediv__(self, o):
        o = Interval.lift(o)
        return self * o.reciprocal()

    def __rtruediv__(self, o):
        return Interval.lift(o) * self.reciprocal()

    # -- elementary functions ------------------------------------------------------------------
    def sq(self):
        with np.errstate(over="ignore", invalid="ignore"):
            lo2, hi2 = self.lo * self.lo, self.hi * self.hi
        lo = np.where(self.contains_zero(), 0.0, np.minimum(lo2, hi2))
        return Interval(np.maximum(_down(lo), 0.0), _up(np.maximum(lo2, hi2)))

    def sqrt(self):
        """Defined on `[0, inf)`; NaN (no bound) wherever `lo < 0` (module docstring)."""
        bad = ~(self.lo >= 0.0)
        with np.errstate(invalid="ignore"):
            lo = np.maximum(_down(np.sqrt(self.lo)), 0.0)  # IEEE sqrt is correctly rounded
            hi = _up(np.sqrt(self.hi))
        return Interval(_nan_where(bad, lo), _nan_where(bad, hi))

    def exp(self):
        with np.errstate(over="ignore", invalid="ignore"):
            return Interval(np.maximum(_down(np.exp(self.lo), _ULPS), 0.0), _up(np.exp(self.hi), _ULPS))

    def log(self):
        """Defined on `(0, inf)`; NaN (no bound) wherever `lo <= 0`."""
        bad = ~(self.lo > 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            lo, hi = _down(np.log(self.lo), _ULPS), _up(np.log(self.hi), _ULPS)
        return Interval(_nan_where(bad, lo), _nan_where(bad, hi))

    def tanh(self):
        return Interval(np.maximum(_down(np.tanh(self.lo), _ULPS), -1.0),
                        np.minimum(_up(np.tanh(self.hi), _ULPS), 1.0))

    def atan(self):
        return Interval(_down(np.arctan(self.lo), _ULPS), _up(np.arctan(self.hi), _ULPS))

    def fabs(self):
        lo = np.where(self.contains_zero(), 0.0, np.minimum(np.abs(self.lo), np.abs(self.hi)))
        return Interval(lo, self.mag)

    def sign(self):
        """Exact: sign is non-decreasing, so its range is `[sign(lo), sign(hi)]` (the derivative of fabs)."""
        return Interval(np.sign(self.lo), np.sign(self.hi))

    def sin(self):
        return self._periodic(np.sin, peak=_HALF_PI, trough=-_HALF_PI)

    def cos(self):
        return self._periodic(np.cos, peak=0.0, trough=np.pi)

    def _pad(self):
        """Slack of the peak / pole location tests: 8 ulps of the argument (covers the float error of
        `peak + 2 pi k` and of pi itself) plus 1e-15 absolute (fl(pi/2) is 6e-17 below pi/2)."""
        with np.errstate(invalid="ignore", over="ignore"):
            return 8 * np.spacing(np.maximum(np.abs(self.lo), np.abs(self.hi))) + 1e-15

    def _huge(self):
        """True where an end is beyond `2^20` in magnitude or infinite (NaN stays False: it propagates)."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi)) > _PERIODIC_MAX

    def _periodic(self, fn, peak: float, trough: float):
        """Range of sin/cos: endpoint values, raised to +-1 where a peak/trough lies inside."""
        a, b = self.lo, self.hi
        with np.errstate(invalid="ignore"):
            fa, fb = fn(a), fn(b)
            lo, hi = np.minimum(fa, fb), np.maximum(fa, fb)
            # Pad the location test so that round-off never hides an extremum.
            pad = self._pad()
            k_peak = np.ceil((a - pad - peak) / _TWO_PI)
            k_trough = np.ceil((a - pad - trough) / _TWO_PI)
            has_peak = peak + _TWO_PI * k_peak <= b + pad
            has_trough = trough + _TWO_PI * k_trough <= b + pad
            wide = ((b - a) >= _TWO_PI) | self._huge()
        hi = np.where(has_peak | wide, 1.0, np.minimum(_up(hi, _ULPS), 1.0))
        lo = np.where(has_trough | wide, -1.0, np.maximum(_down(lo, _ULPS), -1.0))
        return Interval(lo, hi)

    def tan(self):
        """tan is increasing between its poles `pi/2 + k pi`: `[tan(lo), tan(hi)]`, unbounded when a pole (padded
        as in sin/cos) lies inside, the width reaches pi, or an end is beyond `2^20`."""
        a, b = self.lo, self.hi
        with np.errstate(invalid="ignore", over="ignore"):
            pad = self._pad()
            k = np.ceil((a - pad - _HALF_PI) / np.pi)
            pole = (_HALF_PI + np.pi * k <= b + pad) | ((b - a) >= np.pi) | self._huge()
            lo, hi = _down(np.tan(a), _ULPS), _up(np.tan(b), _ULPS)
        return Interval(np.where(pole, -np.inf, lo), np.where(pole, np.inf, hi))

    def powi(self, k):
        """`x**k` for an integer k (an int, or an integer-valued float of any size): monotone in x for odd k,
        in |x| for even k; negative k through the reciprocal (unbounded when 0 is inside)."""
        k = float(k)
        if k == 0:
            return Interval(np.ones_like(self.lo))  # x**0 = 1, also at 0 (numpy, CasADi)
        if k < 0:
            return self.powi(-k).reciprocal()
        if k == 1:
            return Interval(self.lo, self.hi)
        if k == 2:
            return self.sq()
        with np.errstate(over="ignore", invalid="ignore"):
            if k % 2 == 0:
                m = self.fabs()
                return Interval(np.maximum(_down(np.power(m.lo, k), _ULPS), 0.0), _up(np.power(m.hi, k), _ULPS))
            return Interval(_down(np.power(self.lo, k), _ULPS), _up(np.power(self.hi, k), _ULPS))

    def _pow_real(self, p: float):
        """`x**p` for a constant non-integer p: defined for `x >= 0` only (NaN, no bound, wherever `lo < 0`);
        increasing in x for p > 0, decreasing for p < 0 (unbounded at 0)."""
        bad = ~(self.lo >= 0.0)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            a, b = np.power(self.lo, p), np.power(self.hi, p)
        if p < 0:
            a, b = b, a
        lo, hi = np.maximum(_down(a, _ULPS), 0.0), _up(b, _ULPS)
        return Interval(_nan_where(bad, lo), _nan_where(bad, hi))

    def pow(self, o):
        """`x**y`.  A constant exponent uses `powi` (integer) or `_pow_real`; a varying one `exp(y log x)`,
        which needs `x > 0` (NaN, no bound, elsewhere)."""
        o = Interval.lift(o)
        if o.lo.size and np.all(o.lo == o.hi) and np.all(o.lo == o.lo.flat[0]) and np.isfinite(o.lo.flat[0]):
            p = float(o.lo.flat[0])
            out = self.powi(p) if p == np.floor(p) else self._pow_real(p)
            shape = np.broadcast_shapes(self.lo.shape, o.lo.shape)
            return Interval(np.broadcast_to(out.lo, shape), np.broadcast_to(out.hi, shape))
        return (self.log() * o).exp()

    def hull(self, o) -> "Interval":
        o = Interval.lift(o)
        return Interval(np.minimum(self.lo, o.lo), np.maximum(self.hi, o.hi))
