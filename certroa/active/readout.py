"""LCB readout (eq. final): `R = C_0({x in Omega_sr : mu - beta sigma >= gamma}) U Omega_base`.

The level set is never sampled: a cell counts only if the rigorous bound of `GPPosterior.cell_bounds`
(Lipschitz bounds of mu and sigma over the cell) keeps `mu - beta sigma >= gamma` on the whole cell.

Connectedness rule (what `contains(X)` decides, in full n-D):

* On a stored slice plane (the coordinates outside the pair are 0 to within `PLANE_TOL`; slices pass
  through the SEP): a branch-and-bound quadtree over the square `[-s, s]^2` of the plane certifies cells;
  a certified cell of the finest raster is in R iff it is joined, through certified cells sharing an edge
  or a corner (closed cells, so the union is path-connected), to a certified cell that contains the SEP or
  whose centre lies in the core.  `contains(x) = raster[pixel(x)] or core(x)`.  (Cells that a first-order
  extrapolation from the centre deems hopeless are not refined: a speed heuristic that only loses area.)
  The slice tables are exactly this set (`slice_fraction`), so tables and `contains` agree by construction.
* Elsewhere (radial rule): `x` is in R iff `x` is in the core, or `x in Omega_sr` and the segment from
  `t* x` to `x` is certified piece by piece (adaptive bisection), `t*` the largest `t in {k / 64}` with
  `t x` in the core.  The segment joins x to the core inside the LCB set, so this is a subset of C_0.
  It costs many GP evaluations per point; slice evaluations never use it.

Both rules give subsets of the paper's C_0; a point on several planes is in R if any raster holds it.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from certroa.active.posterior import GPPosterior
from certroa.regions import Region, register

PLANE_TOL = 1e-12


def certify_slice(post: GPPosterior, core: Region, pair, half_width: float, beta: float, gamma: float,
                  base: int = 64, depth: int = 4) -> np.ndarray:
    """`(G, G)` bool raster (`G = base 2^depth`, row index along `pair[0]`) of certified, core-connected cells
    of the plane `x_k = 0 (k not in pair)` over `[-s, s]^2`."""
    n, (i0, i1) = post.n, pair
    G = base * 2**depth
    cert = np.zeros((G, G), dtype=bool)
    plane = np.zeros((n, 2))
    plane[i0, 0] = plane[i1, 1] = 1.0
    h = 2 * half_width / base
    I, J = np.meshgrid(np.arange(base), np.arange(base), indexing="ij")
    cells = np.stack([I.ravel(), J.ravel()], axis=1)
    for level in range(depth + 1):
        if cells.size == 0:
            break
        C = np.zeros((len(cells), n))
        C[:, i0] = -half_width + (cells[:, 0] + 0.5) * h
        C[:, i1] = -half_width + (cells[:, 1] + 0.5) * h
        r = h * np.sqrt(2) / 2
        lo, hi, mid, slope = post.cell_bounds(C, r, beta, basis=plane, centre=True)
        span = 2 ** (depth - level)
        level_cert = np.zeros((base * 2**level,) * 2, dtype=bool)
        good = cells[lo >= gamma]
        level_cert[good[:, 0], good[:, 1]] = True
        cert |= np.repeat(np.repeat(level_cert, span, axis=0), span, axis=1)
        # prune cells a doubled first-order extrapolation from the centre says cannot reach gamma anywhere:
        # pruning can only lose area, never admit any (membership needs lo >= gamma)
        hopeless = mid + 2 * r * slope < gamma
        undecided = cells[(lo < gamma) & (hi >= gamma) & ~hopeless]
        cells = (2 * undecided[:, None, :] + np.array([[0, 0], [0, 1], [1, 0], [1, 1]])[None]).reshape(-1, 2)
        h /= 2
    # seeds: certified pixels containing the SEP (a pixel corner when G is even) or with a centre in the core
    centres = -half_width + (np.arange(G) + 0.5) * (2 * half_width / G)
    P = np.zeros((G * G, n))
    A, B = np.meshgrid(centres, centres, indexing="ij")
    P[:, i0], P[:, i1] = A.ravel(), B.ravel()
    seed = core.contains(P).reshape(G, G)
    mid = G // 2
    seed[mid - 1:mid + 1, mid - 1:mid + 1] = True
    labels, _ = ndimage.label(cert, structure=np.ones((3, 3), dtype=int))
    keep = np.unique(labels[cert & seed])
    return np.isin(labels, keep[keep > 0]) & cert


def certify_points_radial(post: GPPosterior, core: Region, X: np.ndarray, half_width: float, beta: float,
                          gamma: float, max_depth: int = 14) -> np.ndarray:
    """`(m,)` bool: the radial rule for `(m, n)` states (see module docstring); excludes the core test."""
    m = X.shape[0]
    ok = np.all(np.abs(X) <= half_width, axis=1)
    ok &= post.lcb(X, beta) >= gamma if m else ok
    ts = np.arange(65) / 64.0
    t_star = np.zeros(m)
    for t in ts[1:]:
        t_star = np.where(core.contains(X * t), t, t_star)
    # pieces: (point, a, b) of the parameter interval [t*, 1]
    live = np.flatnonzero(ok)
    pts, a, b = live, t_star[live], np.ones(live.size)
    norms = np.linalg.norm(X, axis=1)
    for _ in range(max_depth + 1):
        if pts.size == 0:
            break
        mid = 0.5 * (a + b)
        ray = (X[pts] / norms[pts, None])[:, :, None]
        lo, hi = post.cell_bounds(X[pts] * mid[:, None], 0.5 * (b - a) * norms[pts], beta, basis=ray)
        failed = np.unique(pts[hi < gamma])
        ok[failed] = False
        split = (lo < gamma) & (hi >= gamma) & ok[pts]
        pts, a, b, mid = pts[split], a[split], b[split], mid[split]
        pts, a, b = np.concatenate([pts, pts]), np.concatenate([a, mid]), np.concatenate([mid, b])
    ok[np.unique(pts)] = False  # still undecided at the finest depth
    return ok


@register
class LCBReadout(Region):
    """The probabilistic ROA estimate: GP posterior, core, per-slice rasters (kind `probabilistic`,
    status `estimated`; never a proof of stability, only of the LCB level set).

    Args:
        posterior: the fitted GP.  core: the verified core `Omega_base` (kept as a member).
        pairs: `(S, 2)` slice coordinate pairs.  rasters: `(S, G, G)` bool rasters from `certify_slice`.
        half_width: `s` of `Omega_sr = [-s, s]^n`.  beta, gamma: the LCB level.
    """

    type_name = "lcb_readout"

    def __init__(self, posterior: GPPosterior, core: Region, pairs, rasters, half_width: float, beta: float,
                 gamma: float, max_depth: int = 14, name="lcb_readout", evidence=None):
        super().__init__(core.n, name, "probabilistic", "estimated", evidence)
        self.posterior, self.core = posterior, core
        self.pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)
        self.rasters = np.asarray(rasters, dtype=bool).reshape(len(self.pairs), *np.shape(rasters)[-2:])
        self.half_width, self.beta, self.gamma = float(half_width), float(beta), float(gamma)
        self.max_depth = int(max_depth)

    def _on_plane(self, X: np.ndarray, k: int) -> np.ndarray:
        others = np.ones(self.n, dtype=bool)
        others[self.pairs[k]] = False
        return np.all(np.abs(X[:, others]) <= PLANE_TOL, axis=1)

    def _contains(self, X):
        out = self.core.contains(X)
        on_any = np.zeros(X.shape[0], dtype=bool)
        s = self.half_width
        for k, (i0, i1) in enumerate(self.pairs):
            on = self._on_plane(X, k)
            on_any |= on
            G = self.rasters[k].shape[0]
            inside = on & (np.abs(X[:, i0]) <= s) & (np.abs(X[:, i1]) <= s)
            ia = np.clip(((X[inside, i0] + s) / (2 * s) * G).astype(int), 0, G - 1)
            ib = np.clip(((X[inside, i1] + s) / (2 * s) * G).astype(int), 0, G - 1)
            hit = np.zeros(X.shape[0], dtype=bool)
            hit[np.flatnonzero(inside)] = self.rasters[k][ia, ib]
            out |= hit
        rest = np.flatnonzero(~on_any & ~out)
        if rest.size:
            out[rest] = certify_points_radial(self.posterior, self.core, X[rest], s, self.beta, self.gamma,
                                              self.max_depth)
        return out

    def bounding_box(self):
        """The hull of `[-s, s]^n` (every readout point outside the core lies there) and the core's box."""
        core = self.core.bounding_box()
        if core is None:
            return None
        s = np.full(self.n, self.half_width)
        return np.minimum(-s, core[0]), np.maximum(s, core[1])

    def slice_fraction(self, k: int, window: float) -> float:
        """Fraction of the window `[-w, w]^2` of slice k in R, on the raster's pixel centres inside it."""
        i0, i1 = self.pairs[k]
        G = self.rasters[k].shape[0]
        c = -self.half_width + (np.arange(G) + 0.5) * (2 * self.half_width / G)
        c = c[np.abs(c) <= window]
        A, B = np.meshgrid(c, c, indexing="ij")
        X = np.zeros((A.size, self.n))
        X[:, i0], X[:, i1] = A.ravel(), B.ravel()
        frac = float(self.contains(X).mean())
        return frac * (len(c) * 2 * self.half_width / G) ** 2 / (2 * window) ** 2

    def _arrays(self):
        core_meta, core_arr = self.core.state()
        arrays = {**self.posterior.arrays(), "pairs": self.pairs, "rasters": np.packbits(self.rasters, axis=-1),
                  **{f"core__{k}": v for k, v in core_arr.items()}}
        params = {**self.posterior.params(), "core": core_meta, "half_width": self.half_width, "beta": self.beta,
                  "gamma": self.gamma, "max_depth": self.max_depth, "raster_size": int(self.rasters.shape[-1])}
        return params, arrays

    @classmethod
    def _from_arrays(cls, params, arrays, common):
        post = GPPosterior.from_saved(params, arrays)
        core = Region.from_state(params["core"], {k[6:]: v for k, v in arrays.items() if k.startswith("core__")})
        G = params["raster_size"]
        rasters = np.unpackbits(arrays["rasters"], axis=-1, count=G).astype(bool)
        return cls(post, core, arrays["pairs"], rasters, params["half_width"], params["beta"], params["gamma"],
                   params["max_depth"], common["name"], common["evidence"])
