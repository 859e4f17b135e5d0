"""Cells: axis boxes `[lo, hi]` as `(m, n)` arrays of corners, the verifier's and the branch and bounds' unit of work.

`grid` covers a box with `k^n` equal cells, `split` bisects cells along their longest edge, `faces` covers the
boundary of a box with degenerate cells (zero width on one axis), and `domain_box` chooses the box a level set is
verified on.  numpy only; no library offers vectorised boxes of this kind (interval packages work per number).
"""

from __future__ import annotations

import numpy as np

from certroa.errors import ConfigError


def split(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bisect every box along its longest edge; `(m, n)` each in, `(2m, n)` children out (first halves first)."""
    m = lo.shape[0]
    ax = np.argmax(hi - lo, axis=1)
    mid = 0.5 * (lo[np.arange(m), ax] + hi[np.arange(m), ax])
    lo2, hi1 = lo.copy(), hi.copy()
    hi1[np.arange(m), ax] = mid
    lo2[np.arange(m), ax] = mid
    return np.concatenate([lo, lo2]), np.concatenate([hi1, hi])


def grid(lo: np.ndarray, hi: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The `k^n` cells of a `k x ... x k` grid on the box `[lo, hi]` (`(n,)` each); `(k^n, n)` corners out."""
    return _grid(lo, hi, [k] * lo.size)


def _grid(lo: np.ndarray, hi: np.ndarray, counts: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """The `prod(counts)` cells of a grid with `counts[i]` cells on axis i, row-major in the axes ("ij")."""
    n = lo.size
    edges = [np.linspace(lo[i], hi[i], counts[i] + 1) for i in range(n)]
    idx = np.stack(np.meshgrid(*[np.arange(c) for c in counts], indexing="ij"), -1).reshape(-1, n)
    glo = np.stack([edges[i][idx[:, i]] for i in range(n)], 1)
    ghi = np.stack([edges[i][idx[:, i] + 1] for i in range(n)], 1)
    return glo, ghi


def faces(lo: np.ndarray, hi: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Cells covering the 2n faces of the box `[lo, hi]` (each a degenerate box, zero width on one axis), a
    `k^(n-1)` grid per face, each cell once: `(2n k^(n-1), n)` corners, faces in the order x0 = lo, x0 = hi,
    x1 = lo, ..., each face's grid row-major in the other axes."""
    n = lo.size
    out_lo, out_hi = [], []
    for i in range(n):
        for side in (lo[i], hi[i]):
            a, b = lo.copy(), hi.copy()
            a[i] = b[i] = side
            glo, ghi = _grid(a, b, [1 if j == i else k for j in range(n)])  # one cell across the zero-width axis
            out_lo.append(glo)
            out_hi.append(ghi)
    return np.concatenate(out_lo), np.concatenate(out_hi)


def domain_box(candidate, c: float, domain) -> tuple[np.ndarray, np.ndarray, bool]:
    """The box `(lo, hi, needs_face_check)` a level c of `candidate` is verified on.

    The candidate's proven box around `{V <= c}` (`sublevel_box`) when it fits inside `domain` (or no domain is
    given); else `domain` itself (a `Box` or `(lo, hi)`), on whose faces `V > c` must then be proven.
    """
    box = candidate.sublevel_box(c)
    if domain is not None:
        dlo, dhi = (np.asarray(domain.lo, float), np.asarray(domain.hi, float)) if hasattr(domain, "lo") \
            else (np.asarray(domain[0], float), np.asarray(domain[1], float))
        if dlo.shape != (candidate.n,) or dhi.shape != (candidate.n,) or np.any(dlo >= dhi):
            raise ConfigError(f"domain must be a Box or (lo, hi) of shape ({candidate.n},) with lo < hi")
        if box is not None and np.all(box[0] >= dlo) and np.all(box[1] <= dhi):
            return box[0], box[1], False
        return dlo, dhi, True
    if box is None:
        raise ConfigError("this candidate cannot bound {V <= c}; pass domain=(lo, hi), a box whose boundary "
                          "lies outside the sublevel set")
    return box[0], box[1], False
