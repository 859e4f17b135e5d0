"""`NeuralCandidate`: the neural V behind the verifier's `Candidate` contract.

Point values use the float64 numpy replay of the network (`NetworkArrays`); per-cell bounds use the
rigorous interval propagation of `bounds.py`, processed in chunks of `chunk` cells to bound memory
(the second-derivative enclosure holds `(chunk, width, n, n)` intervals per layer).
"""

from __future__ import annotations

import numpy as np

from certroa.certificates.candidate import Candidate, CellBounds
from certroa.certificates.neural import bounds as nb
from certroa.certificates.neural.network import NetworkArrays


class NeuralCandidate(Candidate):
    """`V(x) = ||phi(x) - phi(0)||^2 + eps ||x||^2` with rigorous cell bounds.

    Args:
        net: the network weights (`LyapunovNet.arrays()` or loaded from a region file).
        chunk: cells bounded per numpy pass.
    """

    def __init__(self, net: NetworkArrays, chunk: int = 4096):
        self.net, self.n, self.chunk = net, net.n, int(chunk)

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
        out = [nb.value_interval(self.net, L, H) for L, H in self._chunks(lo, hi)]
        return np.concatenate([o.lo for o in out]), np.concatenate([o.hi for o in out])

    def lie_upper(self, system, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """`(m,)` rigorous upper bounds of `grad V . f` per cell (centred form, `bounds.lie_upper`)."""
        out = [nb.lie_upper(self.net, system, L, H) for L, H in self._chunks(lo, hi)]
        return np.concatenate(out) if out else np.zeros(0)

    def sublevel_box(self, c: float):
        """`V >= eps ||x||^2`, so `{V <= c}` lies in the ball, hence the box, of radius `sqrt(c / eps)`."""
        r = float(np.sqrt(max(c, 0.0) / self.net.eps)) * (1 + 1e-12)
        return -r * np.ones(self.n), r * np.ones(self.n)
