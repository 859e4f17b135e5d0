"""Same data, other posterior: rebuild a saved LCB readout's GP with another inducing set, targets or noise, and
measure the pointwise LCB `mu - beta sigma >= gamma` (or the core) on a box truth set at a grid of levels.

    python benchmarks/expansion_variants.py case2 RUN_DIR READOUT.npz BOX.npz w=1000 m=2000 exact=1 negc=6.5 lub=0.5

Variants (each against `saved`, the readout's own posterior): `m=K` K farthest-point inducing states of all data;
`w=K` K of the data inside the window box; `exact=1` the exact GP of all data; `s2=V` / `alpha=V` another
outputscale / noise; `negc=C` the unstable side's targets `y -> -|y|^C` (= its time scale tau / C) with the
hyperparameters refitted (60 Adam steps); `lub=U` the length-scale upper bound U w, refitted.  Prints, per
variant, the coverage / false states at (3, 0.1) and the best coverage among the levels whose false states are at
most 0, 2, 5, 10, 20, 40 (the trade-off curve on fixed data; the acquisition did not see the variant).  Also prints
the unstable queries' target times in units of tau (`-ln|y|`), the step the `unstable_scale` setting removes.
The pointwise test is a proxy (the readout also asks the segment from the core); `expansion_readout.py` reads the
full rule.  Session 9 rows: benchmarks/results/expansion.md.
"""

import sys

import numpy as np
import torch
from scipy.spatial import cKDTree

import certroa
from certroa.active.posterior import GPPosterior
from certroa.active.surrogate import GPSurrogate, farthest_points
from certroa.regions import load_region

LEVELS = [(b, g) for b in (0.5, 1.0, 1.5, 2.0, 2.5, 3.0) for g in (0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4)]
LIMITS = (0, 2, 5, 10, 20, 40)


def curve(post, Xb, lab, incore) -> str:
    mu, sd = post.mean_std(Xb)
    rows = []
    for b, g in LEVELS:
        ok = (mu - b * sd >= g) | incore
        rows.append(((ok & (lab == 1)).sum() / lab.sum(), int((ok & (lab == 0)).sum()), b, g))
    at3 = next(r for r in rows if (r[2], r[3]) == (3.0, 0.1))
    best = [max((r for r in rows if r[1] <= k), default=(0.0, 0, 0, 0)) for k in LIMITS]
    return (f"s2 {post.outputscale:.3f} (3,0.1): {at3[0]:.3f}/{at3[1]} | best coverage at false <= "
            + " ".join(f"{k}:{r[0]:.3f}({r[2]},{r[3]})" for k, r in zip(LIMITS, best, strict=True)))


def refit(P, y, w, upper=1.0):
    gp = GPSurrogate(P.alpha, (0.1 * w, upper * w), (0.05, 4.0), 60, 0.05, ard=True, sparse=True, inducing=1000)
    return gp.fit(P.X, y)


def variant(kind: str, val: str, P, w):
    if kind == "exact":
        return GPPosterior.from_data(P.X, P.y, P.outputscale, P.lengthscales, P.alpha)
    if kind in ("m", "w"):
        idx = np.arange(len(P.X)) if kind == "m" else np.flatnonzero(np.all(np.abs(P.X) <= w, axis=1))
        Z = P.X[idx[farthest_points(P.X[idx], int(val), P.lengthscales, None)]]
        return GPPosterior.from_sparse(P.X, P.y, Z, P.outputscale, P.lengthscales, P.alpha)
    if kind in ("s2", "alpha"):
        s2, alpha = (float(val), P.alpha) if kind == "s2" else (P.outputscale, float(val))
        return GPPosterior.from_sparse(P.X, P.y, P.Z, s2, P.lengthscales, alpha)
    if kind == "negc":
        return refit(P, np.where(P.y < 0, -np.abs(P.y) ** float(val), P.y), w)
    if kind == "lub":
        return refit(P, P.y, w, float(val))
    raise SystemExit(f"unknown variant {kind}")


def main() -> None:
    torch.set_num_threads(1)
    case, run, path, box = sys.argv[1:5]
    system = certroa.load_case(case)
    R = load_region(path)
    P, w = R.posterior, system.evaluation.window
    d = np.load(box)
    Xb, lab = d["X"], d["labels"]
    incore = R.core.contains(Xb)
    try:
        Q = np.load(f"{run}/expansion/queries.npy")
        dist, idx = cKDTree(P.X).query(Q)
        yq = P.y[idx[dist < 1e-12]]
        for side, sel in (("stable", yq > 0), ("unstable", yq < 0)):
            q = np.quantile(-np.log(np.abs(yq[sel])), [0.1, 0.5, 0.9])
            print(f"{side} queries ({sel.sum()}): T / tau quantiles 10/50/90 % {np.round(q, 3)}")
    except FileNotFoundError:
        pass
    print(f"{'saved':12s}", curve(P, Xb, lab, incore), flush=True)
    for arg in sys.argv[5:]:
        kind, val = arg.split("=")
        print(f"{arg:12s}", curve(variant(kind, val, P, w), Xb, lab, incore), flush=True)


if __name__ == "__main__":
    main()
