"""Initial data D_0 without any oracle call (paper Section III-C.1).

* Positives: uniform samples of the verified core `Omega_base` (every state there is stable by proof),
  by rejection sampling from a bounding box of the core (`core_bounding_box`), plus the SEP itself; and samples
  just inside the core's boundary (`core_boundary_samples`), where the readout's segments start.
* Negatives: pseudo-labels 0 on the surface of the box `[-r, r]^n` with `r = far_scale * w`, just outside
  the search domain `[-s, s]^n` (`s = domain_scale * w < r`).  Why there: far deviations lose
  synchronism, but the placement must not contradict oracle evidence inside the domain, where the readout
  lives; being outside Omega_sr they are never queried and never read out, they only pull mu down at
  the rim, which keeps `J = sigma 1{mu > 1/2}` from steering probes to the domain's edge before evidence
  exists.  They are soft (noise alpha), so later oracle labels nearby override them.
"""

from __future__ import annotations

import numpy as np

from certroa.active.core_exit import core_parts
from certroa.active.readout import core_exit  # the same search the readout rule uses
from certroa.errors import ConfigError
from certroa.regions import QuadraticSublevel, Region


def core_bounding_box(core: Region, rng: np.random.Generator, n_rays: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """`(lo, hi)` `(n,)` of a box containing the core.

    The core's own `bounding_box()` (exact for ellipsoids, the domain box of a neural sublevel set, ...); else an
    estimate by stepping out along `n_rays` random rays until they leave the core, enlarged by 1.5 (rejection
    sampling then only loses the part of the core outside this estimate, which costs positives, not soundness).
    """
    box = core.bounding_box()
    if box is not None:
        return box
    n = core.n
    U = rng.standard_normal((n_rays, n))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    t = np.geomspace(1e-6, 10.0, 400)
    inside = np.stack([core.contains(U * ti) for ti in t], axis=1)  # (rays, t)
    if not inside[:, 0].any():
        raise ConfigError("the core region does not contain the SEP's neighbourhood; cannot sample positives")
    first_out = np.where(inside.all(axis=1), len(t) - 1, np.argmin(inside, axis=1))
    half = 1.5 * np.max(np.abs(U) * t[first_out][:, None], axis=0)
    return -half, half


def core_samples(core: Region, m: int, rng: np.random.Generator, max_rounds: int = 200) -> np.ndarray:
    """`(m + 1, n)` states in the core: the SEP and `m` uniform samples by rejection from the bounding box."""
    lo, hi = core_bounding_box(core, rng)
    out = [np.zeros((1, core.n))]
    got = 0
    for _ in range(max_rounds):
        if got >= m:
            break
        Z = rng.uniform(lo, hi, size=(max(4 * m, 64), core.n))
        Z = Z[core.contains(Z)][: m - got]
        out.append(Z)
        got += len(Z)
    if got < m and isinstance(core, QuadraticSublevel):
        # in high dimension an ellipsoid fills a vanishing share of its bounding box (n = 18: ~1e-9 for a ball),
        # so rejection draws nothing: sample it directly (uniform in the ellipsoid, x = sqrt(c) L^-T u)
        return np.concatenate([np.zeros((1, core.n)), ellipsoid_samples(core.P, core.c, m, rng)])
    if got < m:
        parts = _parts_samples(core, m - got, rng)
        if parts is not None:
            return np.concatenate(out + [parts])
        raise ConfigError(f"drew only {got} of {m} core samples; the core's bounding box is far too loose")
    return np.concatenate(out)


def _parts_samples(core: Region, m: int, rng: np.random.Generator) -> np.ndarray | None:
    """`(m, n)` states of a core made of parts (a flow certificate, a union), or None for a core of one part.

    A flow certificate's boxes spread over the window while their volume is tiny in n-D (Case III: 1 of 30
    rejection draws), so rejection from the union's bounding box fails; each part is sampled on its own instead:
    half the states in the plain parts (each by `core_samples`, parts it cannot sample skipped), the rest
    uniform in proven boxes chosen uniformly at random.  Every state lies in the core (each part is a subset);
    the draw is no longer uniform over the core, which D_0's positives do not need."""
    plain, flows = core_parts(core)
    if not flows and len(plain) <= 1:
        return None
    got = []
    k_plain = m // 2 if flows else m
    usable = []
    for part in plain:
        try:
            usable.append(core_samples(part, max(k_plain // max(len(plain), 1), 1), rng)[1:])
        except ConfigError:
            continue
    if usable:
        got.append(np.concatenate(usable)[:k_plain])
    lo = np.concatenate([f.boxes["lo"] for f in flows]) if flows else np.zeros((0, core.n))
    hi = np.concatenate([f.boxes["hi"] for f in flows]) if flows else np.zeros((0, core.n))
    rest = m - sum(len(g) for g in got)
    if rest > 0 and len(lo):
        pick = rng.integers(0, len(lo), rest)
        got.append(rng.uniform(lo[pick], hi[pick]))
    X = np.concatenate(got) if got else np.zeros((0, core.n))
    return X[core.contains(X)] if len(X) >= m // 2 else None


def ellipsoid_samples(P: np.ndarray, c: float, m: int, rng: np.random.Generator) -> np.ndarray:
    """`(m, n)` uniform samples of `{x^T P x <= c}`: `u` uniform in the unit ball (normal direction, radius
    `U^(1/n)`), `x = sqrt(c) L^-T u` with `P = L L^T`; each kept only if `x^T P x <= c` holds in float64."""
    n = P.shape[0]
    L = np.linalg.cholesky(P)
    out, got = [], 0
    while got < m:
        U = rng.standard_normal((m, n))
        U *= (rng.uniform(size=(m, 1)) ** (1.0 / n)) * (1 - 1e-9) / np.linalg.norm(U, axis=1, keepdims=True)
        X = np.sqrt(c) * np.linalg.solve(L.T, U.T).T
        X = X[np.einsum("mi,ij,mj->m", X, P, X) <= c][: m - got]
        out.append(X)
        got += len(X)
    return np.concatenate(out)


def core_boundary_samples(core: Region, m: int, rng: np.random.Generator) -> np.ndarray:
    """`(m', n)` states of the core near its boundary, `m' <= m`: along `m` random directions (uniform on the
    sphere, scaled to the core's bounding box), the last core point the readout's `core_exit` finds.

    Exits inside a flow certificate's proven boxes are dropped: a Lyapunov level set's boundary lies deep inside
    the ROA, so positives there let the LCB clear the level where the readout's segments start; the flow boxes
    reach up to the ROA's own boundary, and positives there make the smooth GP claim a shell of unstable states
    just beyond it (Case I with the flow core: worst-slice false inclusion 1.17 % with them, 0.09 % without;
    benchmarks/results/expansion.md, session 5)."""
    if m == 0:
        return np.zeros((0, core.n))
    lo, hi = core_bounding_box(core, rng)
    U = rng.standard_normal((m, core.n))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    reach = np.max(np.abs(U) / np.maximum(np.maximum(np.abs(lo), np.abs(hi)), 1e-300), axis=1)
    X = U / reach[:, None]  # the point where the ray leaves the bounding box
    t, found = core_exit(core, X)
    B = (X * t[:, None])[found & (t > 0)]
    for boxes in core_parts(core)[1]:
        B = B[~boxes.index.contains_points(B)]
    return B


def far_field(n: int, m: int, half_width: float, rng: np.random.Generator) -> np.ndarray:
    """`(m, n)` points on the surface of `[-half_width, half_width]^n` (random directions, radially projected)."""
    if m == 0:
        return np.zeros((0, n))
    U = rng.standard_normal((m, n))
    return half_width * U / np.max(np.abs(U), axis=1, keepdims=True)
