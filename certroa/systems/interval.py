"""Batched interval arithmetic with outward rounding, for rigorous bounds of CasADi expressions.

An `Interval` holds two float64 arrays `lo <= hi` of the same shape (typically `(m,)`, one entry per
cell of a verification grid).  Every operation returns an enclosure of the exact real range: the
floating-point result is widened outward by a few ulps (`np.nextafter` / `np.spacing`) so round-off
can never make a bound optimistic.  No sampling is involved anywhere.

Why by hand: the interval packages on PyPI (e.g. `mpmath.iv`, `pyinterval`) work on scalars, one
interval at a time; certroa bounds 10^5-10^6 cells per verifier call and needs vectorised numpy.
"""

from __future__ import annotations

import numpy as np

_TWO_PI = 2.0 * np.pi
_HALF_PI = 0.5 * np.pi


def round_down(v: np.ndarray, ulps: int = 1) -> np.ndarray:
    """v moved `ulps` units in the last place toward -inf (infinities unchanged)."""
    with np.errstate(invalid="ignore"):
        out = v - ulps * np.spacing(np.abs(v))
    return np.where(np.isfinite(v), out, v)


def round_up(v: np.ndarray, ulps: int = 1) -> np.ndarray:
    """v moved `ulps` units in the last place toward +inf (infinities unchanged)."""
    with np.errstate(invalid="ignore"):
        out = v + ulps * np.spacing(np.abs(v))
    return np.where(np.isfinite(v), out, v)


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
        return Interval(_down(self.lo + o.lo), _up(self.hi + o.hi))

    __radd__ = __add__

    def __sub__(self, o):
        o = Interval.lift(o)
        return Interval(_down(self.lo - o.hi), _up(self.hi - o.lo))

    def __rsub__(self, o):
        return Interval.lift(o) - self

    def __neg__(self):
        return Interval(-self.hi, -self.lo)

    def __mul__(self, o):
        o = Interval.lift(o)
        p = np.stack([self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi])
        # 0 * inf would give nan; an infinite factor times anything non-zero is unbounded anyway
        p = np.where(np.isnan(p), 0.0, p)
        return Interval(_down(p.min(axis=0)), _up(p.max(axis=0)))

    __rmul__ = __mul__

    def reciprocal(self):
        bad = self.contains_zero()
        with np.errstate(divide="ignore", invalid="ignore"):
            lo = np.where(bad, -np.inf, _down(1.0 / self.hi))
            hi = np.where(bad, np.inf, _up(1.0 / self.lo))
        # 1/x overflowing to +-inf for a tiny |x|: the exact value is finite, so the far end stays open
        big = np.finfo(np.float64).max
        lo = np.where(lo == np.inf, big, lo)
        hi = np.where(hi == -np.inf, -big, hi)
        return Interval(lo, hi)

    def __truediv__(self, o):
        o = Interval.lift(o)
        return self * o.reciprocal()

    def __rtruediv__(self, o):
        return Interval.lift(o) * self.reciprocal()

    # -- elementary functions ------------------------------------------------------------------
    def sq(self):
        lo2, hi2 = self.lo * self.lo, self.hi * self.hi
        lo = np.where(self.contains_zero(), 0.0, np.minimum(lo2, hi2))
        return Interval(np.maximum(_down(lo), 0.0), _up(np.maximum(lo2, hi2)))

    def sqrt(self):
        lo = np.maximum(_down(np.sqrt(np.maximum(self.lo, 0.0)), 2), 0.0)
        return Interval(lo, _up(np.sqrt(np.maximum(self.hi, 0.0)), 2))

    def exp(self):
        return Interval(np.maximum(_down(np.exp(self.lo), 2), 0.0), _up(np.exp(self.hi), 2))

    def log(self):
        with np.errstate(divide="ignore", invalid="ignore"):
            lo = np.where(self.lo > 0, _down(np.log(np.maximum(self.lo, 1e-320)), 2), -np.inf)
            hi = np.where(self.hi > 0, _up(np.log(np.maximum(self.hi, 1e-320)), 2), -np.inf)
        return Interval(lo, hi)

    def tanh(self):
        return Interval(np.maximum(_down(np.tanh(self.lo), 2), -1.0), np.minimum(_up(np.tanh(self.hi), 2), 1.0))

    def atan(self):
        return Interval(_down(np.arctan(self.lo), 2), _up(np.arctan(self.hi), 2))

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

    def _periodic(self, fn, peak: float, trough: float):
        """Range of sin/cos: endpoint values, raised to +-1 where a peak/trough lies inside."""
        a, b = self.lo, self.hi
        fa, fb = fn(a), fn(b)
        lo, hi = np.minimum(fa, fb), np.maximum(fa, fb)
        # Pad the location test by a few ulps of the argument so round-off never hides an extremum.
        pad = 8 * np.spacing(np.maximum(np.abs(a), np.abs(b))) + 1e-15
        k_peak = np.ceil((a - pad - peak) / _TWO_PI)
        k_trough = np.ceil((a - pad - trough) / _TWO_PI)
        has_peak = peak + _TWO_PI * k_peak <= b + pad
        has_trough = trough + _TWO_PI * k_trough <= b + pad
        wide = (b - a) >= _TWO_PI
        hi = np.where(has_peak | wide, 1.0, np.minimum(_up(hi, 4), 1.0))
        lo = np.where(has_trough | wide, -1.0, np.maximum(_down(lo, 4), -1.0))
        return Interval(lo, hi)

    def powi(self, k: int):
        """x**k for an integer k (exact monotonicity cases)."""
        if k == 0:
            return Interval(np.ones_like(self.lo))
        if k < 0:
            return self.powi(-k).reciprocal()
        if k % 2 == 0:
            m = self.fabs()
            return Interval(np.maximum(_down(m.lo**k, 2 * k), 0.0), _up(m.hi**k, 2 * k))
        return Interval(_down(self.lo**k, 2 * k), _up(self.hi**k, 2 * k))

    def pow(self, o):
        o = Interval.lift(o)
        if np.all(o.lo == o.hi) and np.all(o.lo == np.round(o.lo)):
            return self.powi(int(o.lo.flat[0])) if np.all(o.lo == o.lo.flat[0]) else (self.log() * o).exp()
        return (self.log() * o).exp()

    def hull(self, o) -> "Interval":
        o = Interval.lift(o)
        return Interval(np.minimum(self.lo, o.lo), np.maximum(self.hi, o.hi))
