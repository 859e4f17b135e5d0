"""LCB readout (paper eq. final) with one membership rule for every state of R^n.

    R = Omega_base  U  { x in Omega_sr : the segment [t_c x, x] lies in {mu - beta sigma >= gamma} }

`Omega_sr = [-s, s]^n`, `Omega_base` the verified core (any verified Region: an ellipsoid, a neural sublevel set,
a flow-certified region with its boxes, a union of those), `t_c = t_c(x)` a parameter with `t_c x` in the core
(the core's last point along the ray from the SEP that `certroa.active.core_exit` finds).  The segment is
certified piece by piece with the rigorous cell bounds of `GPPosterior.cell_bounds` (adaptive bisection of
`[t_c, 1]`, most pieces decided without the costly part of their bounds); the level set is never sampled.  The
segment joins x to a point of the core inside the LCB set, so R is a subset of the paper's
`C_0({mu - beta sigma >= gamma}) U Omega_base`: a star-shaped (from the core, along rays from the SEP) part of it.
On the paper's cases the true ROA is star-shaped in this sense on 99.2-100 % of every slice (101 x 101 truth maps).

The rule is the same on and off the evaluation planes (no rasters, no plane tolerance): the slice tables and the
box figures are Monte-Carlo or grid measurements of this one set.  The readout is probabilistic (kind
`probabilistic`, status `estimated`): its cell bounds are rigorous with respect to the GP posterior it stores,
never a proof of stability; `certroa audit` gives the statistical statement about its unstable fraction.
"""

from __future__ import annotations

import numpy as np

from certroa.active.cell_bounds import CentreBounds, round_off
from certroa.active.core_exit import EXIT_GRID, EXIT_REFINE, core_exit  # noqa: F401 (re-exported)
from certroa.active.posterior import GPPosterior
from certroa.regions import Region, register


def certify_points_radial(post: GPPosterior, core: Region, X: np.ndarray, half_width: float, beta: float,
                          gamma: float, max_depth: int = 14, cheap: bool = True) -> np.ndarray:
    """The readout's rule outside the core, for `(m, n)` states (the core test itself is not made).

    Contract: returns `(m,)` bool; True only if `x` is in `[-s, s]^n` and, for the `t_c` of `core_exit` (a
    parameter with `t_c x` in the core), every state `y` of the segment `[t_c x, x]` has
    `mu(y) - beta sigma(y) >= gamma`, proven by `cell_bounds` on pieces of the segment (bisected until each
    piece is decided, at most `max_depth` times; pieces still undecided then count as failed).

    Cost: the pieces carry `CentreBounds` (sigma at x from the pointwise test, then each piece's computed values
    widened to its halves), so most pieces are decided without the `O(M^2)` part of their bounds, and decided
    as the full bounds decide them (`certroa.active.cell_bounds`, cheap decisions); `cheap=False` computes every
    piece's bounds in full (the reference the tests and `benchmarks/readout_cost.py` compare with).
    """
    m = X.shape[0]
    ok = np.zeros(m, dtype=bool)
    live = np.flatnonzero(np.all(np.abs(X) <= half_width, axis=1))
    if live.size:  # necessary conditions first, cheapest first: mu >= gamma, then the pointwise LCB
        live = live[post.mean(X[live]) >= gamma]
    sd_x = np.zeros(0)
    if live.size:
        mu_x, sd_x = post.mean_std(X[live])
        keep = mu_x - beta * sd_x >= gamma
        live, sd_x = live[keep], sd_x[keep]
    if live.size == 0:
        return ok
    t_c, found = core_exit(core, X[live])
    live, t_c, sd_x = live[found], t_c[found], sd_x[found]
    ok[live] = True
    norms = np.linalg.norm(X, axis=1)
    s2 = post.outputscale
    rays = X[live] / norms[live, None]
    stretch = np.linalg.norm(rays / post.lengthscales, axis=1)  # scaled length per unit along each ray
    # pieces (point, [a, b] of the ray parameter, bounds at the piece's centre): the first is the whole segment,
    # its centre a scaled distance (1 - t_c) ||x|| / 2 from x
    pts, a, b = np.arange(live.size), t_c, np.ones(live.size)
    hints = CentreBounds.around(sd_x, round_off(post), s2).widen(0.5 * (b - a) * norms[live] * stretch, s2)
    for _ in range(max_depth + 1):
        if pts.size == 0:
            break
        mid = 0.5 * (a + b)
        x = X[live[pts]]
        r = 0.5 * (b - a) * norms[live[pts]]
        lo, hi, info, _ = post.cell_bounds(x * mid[:, None], r, beta, basis=rays[pts][:, :, None],
                                           gamma=gamma if cheap else None, hints=hints, info=True)
        ok[live[np.unique(pts[hi < gamma])]] = False
        split = (lo < gamma) & (hi >= gamma) & ok[live[pts]]
        pts, a, b, mid, r = pts[split], a[split], b[split], mid[split], r[split]
        half = info.take(split).widen(0.5 * r * stretch[pts], s2)  # each half's centre is r / 2 away
        hints = CentreBounds(*(np.concatenate([v, v]) for v in half))
        pts, a, b = np.concatenate([pts, pts]), np.concatenate([a, mid]), np.concatenate([mid, b])
    ok[live[np.unique(pts)]] = False  # still undecided at the finest depth
    return ok


@register
class LCBReadout(Region):
    """The probabilistic ROA estimate (module docstring): GP posterior, verified core, search box, LCB level.

    Kind `probabilistic`, status `estimated`; never a proof of stability, only of the LCB level set of the GP.

    Args:
        posterior: the fitted GP.  core: the verified core `Omega_base` (kept as a member; it is in R).
        half_width: `s` of `Omega_sr = [-s, s]^n`.  beta, gamma: the LCB level.
        max_depth: bisection depth of the segment certification.
    """

    type_name = "lcb_readout"

    def __init__(self, posterior: GPPosterior, core: Region, half_width: float, beta: float, gamma: float,
                 max_depth: int = 14, name="lcb_readout", evidence=None):
        super().__init__(core.n, name, "probabilistic", "estimated", evidence)
        self.posterior, self.core = posterior, core
        self.half_width, self.beta, self.gamma = float(half_width), float(beta), float(gamma)
        self.max_depth = int(max_depth)

    def _contains(self, X):
        out = self.core.contains(X)
        rest = np.flatnonzero(~out)
        if rest.size:
            out[rest] = certify_points_radial(self.posterior, self.core, X[rest], self.half_width, self.beta,
                                              self.gamma, self.max_depth)
        return out

    def bounding_box(self):
        """The hull of `[-s, s]^n` (every readout point outside the core lies there) and the core's box."""
        core = self.core.bounding_box()
        if core is None:
            return None
        s = np.full(self.n, self.half_width)
        return np.minimum(-s, core[0]), np.maximum(s, core[1])

    def _arrays(self):
        core_meta, core_arr = self.core.state()
        arrays = {**self.posterior.arrays(), **{f"core__{k}": v for k, v in core_arr.items()}}
        params = {**self.posterior.params(), "core": core_meta, "half_width": self.half_width, "beta": self.beta,
                  "gamma": self.gamma, "max_depth": self.max_depth}
        return params, arrays

    @classmethod
    def _from_arrays(cls, params, arrays, common):
        post = GPPosterior.from_saved(params, arrays)
        core = Region.from_state(params["core"], {k[6:]: v for k, v in arrays.items() if k.startswith("core__")})
        return cls(post, core, params["half_width"], params["beta"], params["gamma"], params["max_depth"],
                   common["name"], common["evidence"])
