"""Targets K of the flow certificate: proven sets in the ROA, and the rigorous test "the enclosure lies in K".

Only regions a certroa prover produced count: every trust decision goes through `require_verified`, which is
`certroa.regions.trust.require_verified` (the proof record of the set and system, never the label alone).  Entry
tests, each in the coordinates the proof of K was made in (all of certroa's verified regions are stated in the
system's own SEP-shifted coordinates):

* ellipsoid `{(x - z)^T P (x - z) <= c}` (`QuadraticSublevel`, `Ball`): with the float Cholesky factor R of P and
  `eps >= ||P - R^T R||_2` (enclosed), `(x - z)^T P (x - z) <= |R (x - z)|^2 + eps |x - z|^2`, and
  `R (x - z) in R (xhat - z) + (R A) r` over the Lohner set, all outward rounded (no 2^n vertices);
* neural sublevel set `{x in D : V <= c}`: the box hull inside the domain box D AND a rigorous upper bound of V
  over the set `<= c` (the verifier's first-order Taylor model over the hull, maximised over the set itself);
* proven boxes (chaining, `FlowCertified`'s boxes, a verified `Box`): the hull inside one of them (`BoxIndex`);
* a union: any member.
"""

from __future__ import annotations

import numpy as np

from certroa.certificates.flow import rigorous as rg
from certroa.certificates.flow.box_index import BoxIndex
from certroa.certificates.flow.lohner import LohnerSet
from certroa.errors import ConfigError
from certroa.regions import Ball, Box, QuadraticSublevel, Region, Union
from certroa.regions.trust import require_verified as trusted
from certroa.systems.interval import Interval, round_down, round_up

_down, _up = round_down, round_up  # short names for the formulas below


def require_verified(region: Region, system) -> Region:
    """`region` if it may serve as a target K for `system`, else `VerificationError`: the proof-record check of
    `certroa.regions.trust` (kind verified, a record of this very set and system, every child accepted)."""
    return trusted(region, system, role="flow target K")


class EllipsoidTarget:
    """`{x : (x - z)^T P (x - z) <= c}` (module docstring)."""

    def __init__(self, P: np.ndarray, c: float, centre: np.ndarray | None = None, name: str = "ellipsoid"):
        P = 0.5 * (np.asarray(P, float) + np.asarray(P, float).T)
        self.P, self.n, self.c, self.name = P, P.shape[0], float(c), name
        self.z = np.zeros(self.n) if centre is None else np.asarray(centre, float)
        self.R = np.linalg.cholesky(P).T                      # P ~ R^T R
        G, Gr = rg.matmul(self.R.T, None, self.R, None)
        diff = np.abs(P - G) * (1 + 2 * rg.U) + Gr
        self.eps = float(_up(np.sqrt(np.sum(diff * diff)) * (1 + 4 * rg.U), 4))

    def inside(self, S: LohnerSet, hull: Interval) -> np.ndarray:
        out = np.zeros(S.m, bool)
        idx = np.flatnonzero(~self.centre_outside(S))
        if idx.size == S.m:
            return self.bound(S, hull) <= self.c
        if idx.size:
            out[idx] = self.bound(S.take(idx), Interval(hull.lo[idx], hull.hi[idx])) <= self.c
        return out

    def centre_outside(self, S: LohnerSet) -> np.ndarray:
        """`(m,)` True where the set's point `xhat` (r0 = 0, r = 0, no ball part: a point of the set when 0 lies
        in the boxes of r0 and r) has `(xhat - z)^T P (xhat - z) > c`, proven by a rigorous lower bound.  Then
        `bound` (an upper bound of the form over the whole set) exceeds c too: a cheap refusal that refuses no
        set `bound` would accept (most sets far from K end here; it only saves work).

        The lower bound: with d = fl(xhat - z) (relative error <= u per entry) the float form `fl(d^T P d)` is
        within `(gamma_2n + 2.01 u) |d|^T |P| |d|` of the exact form at xhat (Higham 3.1), so
        `fl(d^T P d) - 4 gamma_{2n+4} fl(|d|^T |P| |d|)`, rounded down, is below it."""
        zero = np.all((S.r0_lo <= 0) & (S.r0_hi >= 0) & (S.r_lo <= 0) & (S.r_hi >= 0), axis=1)
        d = S.xhat - self.z
        val = np.sum(d * (d @ self.P), axis=1)
        a = np.abs(d)
        mag = np.sum(a * (a @ np.abs(self.P)), axis=1)
        low = _down(val - 4.0 * rg.gamma(2 * self.n + 4) * mag - rg.TINY, 2)
        return zero & (low > self.c)

    def bound(self, S: LohnerSet, hull: Interval) -> np.ndarray:
        """`(m,)` rigorous upper bound of `(x - z)^T P (x - z)` over each set (module docstring)."""
        d = Interval(S.xhat) - Interval(self.z)
        w1c, w1r = rg.matvec(np.broadcast_to(self.R, S.C.shape), None, *rg.midrad(d))
        wc, wr = rg.add(w1c, w1r, *S.image(self.R))
        mag = np.abs(wc) + wr
        q = np.sum(mag * mag, axis=1)
        dx = hull - Interval(self.z)
        x2 = np.sum(dx.mag ** 2, axis=1)
        return _up((q + self.eps * x2) * (1 + (self.n + 4) * rg.U), 2)


#: relative growth of the half-widths so the box of the affine forms holds the hull after rounding (the neural
#: verifier's own margin, `neural.affine`)
GROW = 1 + 1e-13


class NeuralTarget:
    """`{x in [lo, hi] : V(x) <= c}` of a `NeuralSublevel`.

    The hull H of the set (centre z, half-widths w) must lie in the domain box.  Over H the first-order Taylor
    model of the verifier (`neural.affine`) gives `V(x) <= V_c + g . (x - z) + V_e` for every x in H, with
    float coefficients g; its supremum over the Lohner set itself (not over H) is
    `g . (xhat - z) + sup (C^T g) . r0 + sup (B^T g) . r`, outward rounded.  A thin, rotated set is judged by
    its own extent along g instead of its box hull's.  The bound used is the smaller of this and the box bound.
    """

    def __init__(self, region, name: str = "neural"):
        from certroa.certificates.neural.candidate import NeuralCandidate

        self.cand, self.c, self.name = NeuralCandidate(region.net), float(region.c), name
        self.net = region.net
        self.lo, self.hi = np.asarray(region.lo, float), np.asarray(region.hi, float)

    def inside(self, S: LohnerSet, hull: Interval) -> np.ndarray:
        from certroa.certificates.neural.affine import value_and_grad

        out = np.all((hull.lo >= self.lo) & (hull.hi <= self.hi), axis=1)
        idx = np.flatnonzero(out)
        if idx.size:
            centre = 0.5 * (hull.lo[idx] + hull.hi[idx])
            near = self.cand.value(centre) <= self.c               # cheap filter; the bound below decides
            out[idx[~near]] = False
            idx = idx[near]
        if idx.size:
            lo, hi = hull.lo[idx], hull.hi[idx]
            z = 0.5 * (lo + hi)
            w = np.maximum(hi - z, z - lo) * GROW
            V = value_and_grad(self.net, z, w, grad=False)[0]
            sup = _sup_linear(S.take(idx), V.g, z)
            structured = V.c + V.e + sup
            structured = structured + (np.abs(V.c) + V.e + np.abs(sup)) * 1e-13 + rg.TINY
            out[idx] = np.minimum(structured, V.upper(w)) <= self.c
        return out


def _sup_linear(S: LohnerSet, g: np.ndarray, z: np.ndarray) -> np.ndarray:
    """`(m,)` upper bound of `g . (x - z)` over the Lohner sets S, g `(m, n)` float, z `(m, n)`: the parts
    `xhat - z`, `C r0`, `Q[r0, r0] / 2`, `B r` and the ball `W^-1 y` (`|g . W^-1 y| <= rho |W^-T g|_2`)."""
    G = g[:, None, :]
    d = rg.matvec(G, None, *rg.midrad(Interval(S.xhat) - Interval(z)))
    a = rg.matvec(*rg.matmul(G, None, S.C, None), *S.r0_midrad())
    b = rg.matvec(*rg.matmul(G, None, S.B, None), *S.r_midrad())
    q = rg.matvec(G, None, *S.q_midrad())
    c, r = rg.add(*rg.add(*rg.add(*a, *b), *d), *q)
    out = _up(c[:, 0] + r[:, 0], 2)
    if S.rho is not None:
        u, ur = rg.matmul(np.broadcast_to(S.Wi.T, (S.m,) + S.Wi.shape), None, g[:, :, None], None)
        out = _up(out + _up(S.rho * rg.norm2_up(np.abs(u[..., 0]) + ur[..., 0])), 2)
    return out


class BoxTarget:
    """Proven axis boxes (chaining): the hull inside one of them."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, name: str = "boxes"):
        self.index, self.name = BoxIndex(lo, hi), name

    def inside(self, S: LohnerSet, hull: Interval) -> np.ndarray:
        return self.index.find(hull.lo, hull.hi) >= 0


def targets_of(region: Region, system) -> list:
    """Entry tests for a verified region (after `require_verified`), in a fixed order."""
    require_verified(region, system)
    from certroa.certificates.neural.region import NeuralSublevel

    if isinstance(region, QuadraticSublevel):
        return [EllipsoidTarget(region.P, region.c, name=region.name)]
    if isinstance(region, Ball):
        return [EllipsoidTarget(np.eye(region.n), region.radius**2, region.center, name=region.name)]
    if isinstance(region, NeuralSublevel):
        return [NeuralTarget(region, name=region.name)]
    if isinstance(region, Box):
        return [BoxTarget(region.lo[None], region.hi[None], name=region.name)]
    if isinstance(region, Union):
        return [t for member in region.members for t in targets_of(member, system)]
    if hasattr(region, "flow_targets"):
        return region.flow_targets(system)
    raise ConfigError(f"no entry test for region type {type(region).__name__}; use a quadratic, ball, box, neural, "
                      "union or flow region as K")


class TargetSet:
    """An ordered list of targets; `first(S, hull)` is the index of the first one containing each set."""

    def __init__(self, targets: list):
        self.targets = list(targets)

    @property
    def names(self) -> list[str]:
        return [t.name for t in self.targets]

    def first(self, S: LohnerSet, hull: Interval) -> np.ndarray:
        out = np.full(S.m, -1, dtype=np.int64)
        for k, t in enumerate(self.targets):
            todo = np.flatnonzero(out < 0)
            if todo.size == 0:
                break
            sub = (S, hull) if todo.size == S.m else (S.take(todo), Interval(hull.lo[todo], hull.hi[todo]))
            hit = t.inside(*sub)
            out[todo[hit]] = k
        return out
