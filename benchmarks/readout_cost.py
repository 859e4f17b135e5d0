"""Cost of the readout's membership rule (issue #15): cheap decisions against the full rule, in one run.

    python benchmarks/readout_cost.py RUN/regions/proposed.npz [--grid 101] [--box 20000] [--threads 1]
    python benchmarks/readout_cost.py RUN/regions/proposed.npz --core RUN/regions/flow.npz,RUN/regions/neural.npz

For a saved `LCBReadout`: the `grid x grid` lattice of every slice window (the evaluation planes) and `--box`
uniform samples of the window box `[-w, w]^n` (w = the readout's half-width), each decided by
`certify_points_radial` with `cheap=True` (the default rule) and `cheap=False` (every piece's bounds in full:
the rule as it was); prints CPU seconds of both, their ratio, and how many answers differ (must be 0).  The core
test is timed apart (it is the same in both).  `--core FILE[,FILE...]`: the same posterior read out over the union
of those saved regions instead of the run's core (e.g. with the flow certificate first, as `CORE_ORDER` now
does; a measurement only: the union is not re-proven here).  Also prints the whole `contains` of the readout.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import certroa
from certroa.active import LCBReadout, certify_points_radial
from certroa.regions import Union


def _lattice(n, half, g, a=0, b=1):
    u = np.linspace(-half, half, g)
    A, B = np.meshgrid(u, u, indexing="ij")
    X = np.zeros((g * g, n))
    X[:, a], X[:, b] = A.ravel(), B.ravel()
    return X


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("region")
    ap.add_argument("--grid", type=int, default=101)
    ap.add_argument("--box", type=int, default=20000)
    ap.add_argument("--slices", default="0,1", help="slice planes a,b[;a,b...] (0-based)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--core", default=None, help="saved regions whose union replaces the readout's core")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    ro = certroa.load_region(args.region)
    if args.core:
        core = Union([certroa.load_region(p) for p in args.core.split(",")], name="core")
        ro = LCBReadout(ro.posterior, core, ro.half_width, ro.beta, ro.gamma, ro.max_depth)
    rng = np.random.default_rng(args.seed)
    sets = [(f"slice x{a + 1},x{b + 1} {args.grid}^2", _lattice(ro.n, ro.half_width, args.grid, a, b))
            for a, b in (map(int, s.split(",")) for s in args.slices.split(";"))]
    sets.append((f"box {args.box}", rng.uniform(-ro.half_width, ro.half_width, (args.box, ro.n))))
    print(f"{args.region}: n={ro.n}, posterior {ro.posterior.kind} M={ro.posterior.Z.shape[0]}, "
          f"core {type(ro.core).__name__}, beta={ro.beta}, gamma={ro.gamma}")
    for name, X in sets:
        t = time.process_time()
        inside = ro.core.contains(X)
        t_core = time.process_time() - t
        rest = X[~inside]
        cpu = {}
        for cheap in (True, False):
            t = time.process_time()
            out = certify_points_radial(ro.posterior, ro.core, rest, ro.half_width, ro.beta, ro.gamma, ro.max_depth,
                                        cheap=cheap)
            cpu[cheap] = (time.process_time() - t, out)
        differ = int(np.sum(cpu[True][1] != cpu[False][1]))
        t = time.process_time()
        share = ro.contains(X).mean()
        t_all = time.process_time() - t
        print(f"  {name}: core {inside.mean():.3f} ({t_core:.2f} s), outside {len(rest)}: held "
              f"{int(cpu[True][1].sum())}; CPU s cheap {cpu[True][0]:.2f}, full {cpu[False][0]:.2f}, "
              f"ratio {cpu[False][0] / max(cpu[True][0], 1e-9):.2f}; answers differing {differ}; "
              f"readout.contains {share:.4f} in {t_all:.2f} CPU s")


if __name__ == "__main__":
    main()
