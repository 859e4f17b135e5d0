"""`NeuralCandidate`: the neural V behind the verifier's `Candidate` contract.

Point values use the float64 numpy replay of the network (`NetworkArrays`); per-cell bounds use the
rigorous interval propagation of `bounds.py`, processed in chunks of `chunk` cells to bound memory
(the second-derivative enclosure holds `(chunk, width, n, n)` intervals per layer).
"""

from __future__ import annotations

import numpy as np

from certroa.certificates.candidate import Candidate, CellBounds
from certroa.certificates.neural import affine as af
from certroa.certificates.neural import bounds as nb
from certroa.certificates.neural import crown as cr
from certroa.certificates.neural.network import NetworkArrays
from certroa.errors import ConfigError

_BOUNDS = ("affine", "interval", "both", "crown", "affine+crown")


class NeuralCandidate(Candidate):
    """`V(x) = ||phi(x) - phi(0)||^2 + eps ||x||^2` with rigorous cell bounds.

    Args:
        net: the network weights (`LyapunovNet.arrays()` or loaded from a region file).
        chunk: cells bounded per numpy pass.
        bounds: what the verifier's cell test uses: "affine" (first-order Taylor models, `affine.py`: about 3x
            tighter Lie bounds than intervals on Case II cells and cheaper, no Hessian enclosure; the verifier's
            Lipschitz fallback is then off), "interval" (`bounds.py`: interval enclosures of V, grad V, Hess V,
            the centred-form Lie bound and the Lipschitz fallback), "both" (the smaller of those two), "crown"
            (backward linear bound propagation through the network and its JVP, `crown.py`, min-combined with
            the JVP Taylor model it starts from; no Hessian enclosure, no Lipschitz fallback) or "affine+crown"
            (the smaller of "affine" and "crown" per cell; both are sound).
    """

    def __init__(self, net: NetworkArrays, chunk: int = 4096, bounds: str = "affine"):
        if bounds not in _BOUNDS:
            raise ConfigError(f"bounds must be one of {_BOUNDS}, got {bounds!r}")
        self.net, self.n, self.chunk, self.bounds = net, net.n, int(chunk), bounds

    def identity(self) -> dict:
        """`{"type": "neural", "digest", "bounds"}`: the digest of the weights, biases and eps
        (`NetworkArrays.digest`) and the cell-bound strategy, so `certroa recheck` re-proves a level with the same
        sound bounds it was proven with (another strategy may be looser and leave it inconclusive)."""
        return {"type": "neural", "digest": self.net.digest(), "bounds": self.bounds}

    def value(self, X: np.ndarray) -> np.ndarray:
        return self.net.value(np.asarray(X, float))

    def grad(self, X: np.ndarray) -> np.ndarray:
        return self.net.grad(np.asarray(X, float))

    def _chunks(self, lo, hi):
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        for k in range(0, lo.shape[0], self.chunk):
            yield lo[k:k + self.chunk], hi[k:k + self.chunk]

    def cell_bounds(self, lo: np.ndarray, hi: np.ndarray) -> CellBounds:
        parts = []
        for L, H in self._chunks(lo, hi):
            enc = nb.enclose(self.net, L, H, second=True)
            v = nb.value_interval(self.net, L, H, enc)
            parts.append((v.lo, v.hi, nb.vec_norm_sup(enc.grad), nb.spectral_sup(enc.hess)))
        if not parts:
            e = np.zeros(0)
            return CellBounds(e, e, e, e)
        return CellBounds(*(np.concatenate(p) for p in zip(*parts, strict=True)))

    def value_bounds(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`(m,)` rigorous `(v_lo, v_hi)` only (no second derivatives; cheaper)."""
        los, his = [], []
        for L, H in self._chunks(lo, hi):
            a, b = np.full(L.shape[0], -np.inf), np.full(L.shape[0], np.inf)
            if self.bounds in ("affine", "both", "affine+crown"):
                a, b = af.value_bounds(self.net, L, H)
            if self.bounds in ("interval", "both"):
                iv = nb.value_interval(self.net, L, H)
                a, b = np.maximum(a, iv.lo), np.minimum(b, iv.hi)
            if self.bounds in ("crown", "affine+crown"):
                cl, ch = cr.value_bounds(self.net, L, H)
                a, b = np.maximum(a, cl), np.minimum(b, ch)
            los.append(a)
            his.append(b)
        if not los:
            return np.zeros(0), np.zeros(0)
        return np.concatenate(los), np.concatenate(his)

    def lie_upper(self, system, lo: np.ndarray, hi: np.ndarray, level=None, exclude=None) -> np.ndarray:
        """`(m,)` rigorous upper bounds of `grad V . f` per cell (`bounds` setting), on the part inside
        `{V <= level}` and outside `exclude` when those are given (multiplier bound)."""
        out = [self._lie(system, L, H, None, level, exclude) for L, H in self._chunks(lo, hi)]
        return np.concatenate(out) if out else np.zeros(0)

    def _lie(self, system, L, H, enc, level, exclude):
        out = np.full(L.shape[0], np.inf)
        if self.bounds in ("affine", "both", "affine+crown"):
            out = af.lie_upper(self.net, system, L, H, level=level, exclude=exclude)
        if self.bounds in ("interval", "both"):
            out = np.minimum(out, nb.lie_upper(self.net, system, L, H, enc, level=level, exclude=exclude))
        if self.bounds in ("crown", "affine+crown"):
            out = np.minimum(out, cr.lie_upper(self.net, system, L, H, level=level, exclude=exclude))
        return out

    def bounds_and_lie(self, system, lo, hi, level=None, exclude=None, lie: bool = True):
        """`cell_bounds` and `lie_upper` with one second-order enclosure per chunk (the expensive part), or, with
        affine bounds only, none at all: grad/Hess sups are then reported as inf (no Lipschitz fallback)."""
        parts, direct = [], []
        for L, H in self._chunks(lo, hi):
            if self.bounds in ("affine", "crown", "affine+crown"):
                inf = np.full(L.shape[0], np.inf)
                parts.append((-inf, inf, inf, inf))
                enc = None
            else:
                enc = nb.enclose(self.net, L, H, second=True)
                parts.append((enc.v.lo, enc.v.hi, nb.vec_norm_sup(enc.grad), nb.spectral_sup(enc.hess)))
            if lie:
                direct.append(self._lie(system, L, H, enc, level, exclude))
        if not parts:
            e = np.zeros(0)
            return CellBounds(e, e, e, e), (e if lie else None)
        cb = CellBounds(*(np.concatenate(p) for p in zip(*parts, strict=True)))
        return cb, (np.concatenate(direct) if lie else None)

    def sublevel_box(self, c: float):
        """`V >= eps ||x||^2`, so `{V <= c}` lies in the ball, hence the box, of radius `sqrt(c / eps)`."""
        r = float(np.sqrt(max(c, 0.0) / self.net.eps)) * (1 + 1e-12)
        return -r * np.ones(self.n), r * np.ones(self.n)
