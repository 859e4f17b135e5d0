"""How large a quadratic K could be at n = 18 (a sampled upper bound, never a proof).

The largest level c of the LQR quadratic `V = x^T P x` (`A^T P + P A = -I`) at which `2 x^T P f(x) < 0` on 4 000
uniform directions of each of 12 shells `V = k c` (k = 0.05..1), on a geometric ladder of 60 levels from 1e-5 to
10 (seed 0); then the share of the case's evaluation slices' 101^2 grid points in `{V <= c}`, against the share in
the SEP ellipsoid (`sep_neighbourhood`, the only region verified at n = 18).  Sampling in high dimension misses
thin bad sets: the level is an upper bound of what a sound verifier could prove.

    nice -n 10 timeout 300 python benchmarks/network_lie_bound.py --case ieee39     # prints one JSON line
"""

from __future__ import annotations

import argparse
import json

import numpy as np

import certroa
from certroa.certificates import lqr_matrix, sep_neighbourhood
from certroa.evaluation.slices import slices_of


def shell(L: np.ndarray, c: float, m: int, rng) -> np.ndarray:
    """`(m, n)` states on `{x^T P x = c}`, uniform directions, `L L^T = P^-1`."""
    z = rng.standard_normal((m, L.shape[0]))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    return np.sqrt(c) * z @ L.T


def largest_level(system, P, rng, levels, shells: int = 12, per_shell: int = 4000) -> float:
    L = np.linalg.cholesky(np.linalg.inv(P))
    best = 0.0
    for c in levels:
        for k in np.linspace(0.05, 1.0, shells):
            X = shell(L, c * k, per_shell, rng)
            if np.any(np.einsum("ij,jk,ik->i", X, P, system.f(X)) >= 0):
                return best
        best = float(c)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default="ieee39")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    s = certroa.load_case(a.case)
    P = lqr_matrix(s, "lyap")
    c = largest_level(s, P, np.random.default_rng(a.seed), np.geomspace(1e-5, 10.0, 60))
    X = np.vstack([sl.grid(sl.axis(101)) for sl in slices_of(s)])
    inside = np.einsum("ij,jk,ik->i", X, P, X) <= c
    print(json.dumps({"case": a.case, "n": s.n, "sampled_level": c, "slice_grid_share_pct": 100 * inside.mean(),
                      "sep_ellipsoid_share_pct": 100 * sep_neighbourhood(s).contains(X).mean()}))


if __name__ == "__main__":
    main()
