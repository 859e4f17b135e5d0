"""A proven equilibrium: a tiny box around the origin that contains exactly one zero of f (Krawczyk test).

certroa's models are written in SEP-shifted coordinates, but `f(0)` is only ~1e-16 in float (Case II:
8.6e-15), and a field with `|f(0)| < 1e-9` may have no equilibrium at all.  Every proof that needs an
equilibrium uses this enclosure instead of assuming `f(0) = 0`.

Krawczyk operator (Krawczyk 1969; Moore, Kearfott & Cloud, *Introduction to Interval Analysis*, SIAM 2009, 8.2):
for a box X, a point `x~` in X and any non-singular float matrix Y (here `Df(x~)^-1`),

    K(X) = x~ - Y f(x~) + (I - Y Df(X)) (X - x~),

with `f(x~)` and `Df(X)` enclosed by interval replay of the CasADi graph.  If `K(X)` lies in the interior of X,
then f has exactly one zero x* in X, and `x* in K(X)`.  (Only continuity and the mean-value inclusion
`f(x) - f(y) in Df(X)(x - y)` are used, so the interval hull of `sign` - the Clarke Jacobian of a field written
with `fabs` - is valid too.)  All products are evaluated in outward-rounded interval arithmetic.

A field given in other linear coordinates (`systems.transform`, exact field `(I + G) f_y`, `||G|| < 1`) has the
same zeros as its graph `f_y`, so the enclosure of the graph's zero is that of the exact field.

Why by hand: no maintained vectorised interval-Newton package on PyPI works on CasADi graphs; the test is a few
interval matrix products on top of `systems.interval`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certroa.errors import ModelError
from certroa.systems.interval import Interval
from certroa.systems.interval import round_up as _up

_EPS = np.finfo(np.float64).eps


@dataclass(frozen=True)
class EquilibriumBox:
    """A box `[lo, hi]` (each `(n,)`) holding exactly one zero of f; `radius >= sup_{x in box} ||x||_2`;
    `center` the float Newton point the box was built around; `rounds` the inflation rounds used."""

    lo: np.ndarray
    hi: np.ndarray
    radius: float
    center: np.ndarray
    rounds: int


def _matvec(Y: np.ndarray, v: Interval) -> Interval:
    """`Y v` for a float `(n, n)` Y and an interval vector `(n,)` (outward rounded)."""
    out = Interval(np.zeros(Y.shape[0]))
    for j in range(Y.shape[1]):
        out = out + Interval(Y[:, j]) * Interval(v.lo[j], v.hi[j])
    return out


def _krawczyk(system, Y: np.ndarray, xt: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> Interval:
    n = xt.size
    flo, fhi = system.f_interval(xt[None], xt[None])
    jlo, jhi = system.jacobian_interval(lo[None], hi[None])
    J = Interval(jlo[0], jhi[0])  # (n, n), [i, j] = d f_i / d x_j
    C = Interval(np.eye(n))
    for j in range(n):  # C = I - Y J
        C = C - Interval(Y[:, j][:, None]) * Interval(J.lo[j][None, :], J.hi[j][None, :])
    d = Interval(lo, hi) - Interval(xt)  # X - x~, outward
    K = Interval(xt) - _matvec(Y, Interval(flo[0], fhi[0]))
    for k in range(n):
        K = K + Interval(C.lo[:, k], C.hi[:, k]) * Interval(d.lo[k], d.hi[k])
    return K


def enclose_equilibrium(system, *, newton_steps: int = 4, rounds: int = 12, max_radius: float = 1e-6) -> EquilibriumBox:
    """Prove a unique zero of f in a tiny box around the origin (module docstring).

    Args:
        system: the `System`.
        newton_steps: float Newton steps from 0 for the centre `x~`.
        rounds: epsilon-inflation rounds before giving up.
        max_radius: the zero must lie within this l2 distance of the origin (the SEP of SEP-shifted coordinates).

    Raises:
        ModelError when no zero of f is proven within `max_radius` of the origin.
    """
    n = system.n
    xt = np.zeros(n)
    with np.errstate(all="ignore"):
        for _ in range(newton_steps):
            try:
                step = np.linalg.solve(system.jacobian(xt[None])[0], system.f(xt[None])[0])
            except np.linalg.LinAlgError:
                break
            if not np.all(np.isfinite(step)):
                break
            xt = xt - step
        try:
            Y = np.linalg.inv(system.jacobian(xt[None])[0])
        except np.linalg.LinAlgError:
            Y = None
    hint = ("write the vector field in SEP-shifted coordinates (x = 0 must be an equilibrium: solve f(x) = 0 and "
            "shift), or check the parameters")
    if Y is None or not np.all(np.isfinite(Y)) or not np.all(np.isfinite(xt)) or np.linalg.norm(xt) > max_radius:
        raise ModelError(f"{system.name}: no equilibrium found within {max_radius:g} of the origin "
                         f"(|f(0)| = {float(np.max(np.abs(system.f(np.zeros((1, n)))))):.3g}); {hint}")
    flo, fhi = system.f_interval(xt[None], xt[None])
    r = np.abs(Y) @ np.maximum(np.abs(flo[0]), np.abs(fhi[0]))
    delta = 4.0 * r + 4 * _EPS * np.abs(xt) + 1e-300
    for k in range(rounds):
        lo, hi = xt - delta, xt + delta
        K = _krawczyk(system, Y, xt, lo, hi)
        if np.all(K.lo > lo) and np.all(K.hi < hi):
            blo, bhi = np.maximum(K.lo, lo), np.minimum(K.hi, hi)
            # ||x||_2 <= sqrt(n) max|x_i| (no squares: they would underflow for ends ~1e-300)
            radius = float(_up(np.sqrt(n) * np.max(np.maximum(np.abs(blo), np.abs(bhi))), 4))
            if not radius <= max_radius:
                break
            return EquilibriumBox(blo, bhi, radius, xt, k + 1)
        if not (np.all(np.isfinite(K.lo)) and np.all(np.isfinite(K.hi))):
            break
        delta = 2.0 * np.maximum(delta, np.maximum(xt - K.lo, K.hi - xt))
    raise ModelError(f"{system.name}: could not prove an equilibrium within {max_radius:g} of the origin "
                     f"(interval Krawczyk test failed; |f(0)| = "
                     f"{float(np.max(np.abs(system.f(np.zeros((1, n)))))):.3g}); {hint}")
