"""Where does a saved readout's false inclusion sit?  For the false states (in the readout, unstable in the truth)
and the true claims outside the core, on every truth slice and the box set: |x|, the core exit t_c of the readout's
segment, mu, sigma, the distance to the nearest GP datum and query (length-scale units), and the targets of the ten
nearest data (how many are negative, the smallest).  Then the same readout refitted (same inducing states and
hyperparameters) with the near-zero negative targets (`-1e-3 < y < 0`: the `horizon` verdicts of the
`decision` timing) set to each value given.

    python benchmarks/expansion_false_states.py case2 /tmp/s5c2 BOX.npz -0.3 -1
"""

import sys

import numpy as np
import torch
from scipy.spatial import cKDTree

import certroa
from certroa.active.core_exit import core_exit
from certroa.active.posterior import GPPosterior
from certroa.active.readout import LCBReadout
from certroa.regions import load_region

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from expansion_readout import truth_sets  # noqa: E402


def describe(R, q, X, lab, name):
    post = R.posterior
    ls, y = post.lengthscales, post.y
    inR, incore = R.contains(X), R.core.contains(X)
    false = inR & (lab == 0)
    print(f"{name}: claimed {inR.sum()}, false {false.sum()} (in the core {(false & incore).sum()})")
    for what, m in (("false", inR & (lab == 0) & ~incore), ("true claims", inR & (lab == 1) & ~incore)):
        if not m.any():
            continue
        mu, sd = post.mean_std(X[m])
        t, _ = core_exit(R.core, X[m])
        d, i = cKDTree(post.X / ls).query(X[m] / ls, k=10)
        dq, _ = cKDTree(q / ls).query(X[m] / ls)
        print(f"  {what}: n={m.sum()} |x| {np.median(np.linalg.norm(X[m], axis=1)):.3f} t_c {np.median(t):.3f} "
              f"mu {np.median(mu):.3f} sd {np.median(sd):.4f} d_data {np.median(d[:, 0]):.3f} "
              f"d_query {np.median(dq):.3f} share of negative nn targets {np.mean(y[i] < 0):.2f} "
              f"median smallest nn target {np.median(y[i].min(1)):.3f}")


def main() -> None:
    torch.set_num_threads(1)
    case, run, box = sys.argv[1:4]
    system = certroa.load_case(case)
    R = load_region(f"{run}/regions/proposed.npz")
    q = np.load(f"{run}/expansion/queries.npy")
    post = R.posterior
    near_zero = (post.y > -1e-3) & (post.y < 0)
    print(f"data {len(post.y)}, near-zero negative targets {near_zero.sum()}")
    sets = truth_sets(system, run, box)
    for name, X, lab in sets:
        describe(R, q, X, lab, name)
    for v in map(float, sys.argv[4:]):
        y = np.where(near_zero, v, post.y)
        p2 = GPPosterior.from_sparse(post.X, y, post.Z, post.outputscale, post.lengthscales, post.alpha)
        R2 = LCBReadout(p2, R.core, R.half_width, R.beta, R.gamma, R.max_depth)
        parts = []
        for name, X, lab in sets:
            inR = R2.contains(X)
            cov = (inR & (lab == 1)).sum() / (lab == 1).sum()
            parts.append(f"{name} {cov:.3f}/{100 * (inR & (lab == 0)).mean():.3f}")
        print(f"near-zero targets set to {v}: coverage/false %: " + " ".join(parts), flush=True)


if __name__ == "__main__":
    main()
