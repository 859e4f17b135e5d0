"""Soundness check of saved neural certificates: the certifier contract and the truth maps.

For each region file: `certroa.testing.check_certifier` (0 unstable among `--n` oracle-labelled uniform samples of
the region plus near-boundary samples, Vdot < 0 at the samples outside the recorded exclusion, kind rules, round
trip), and the false inclusions against a `certroa run --truth` directory's maps (grid states of each slice and
the box samples labelled unstable that the region contains).  The truth directory is only read.

    OPENBLAS_NUM_THREADS=1 python benchmarks/neural_check.py case1 /tmp/lead8/c1/run/truth REGION.npz [...]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import certroa
from certroa.testing import check_certifier


def false_inclusions(region, system, truth: Path) -> dict:
    """`{map: [n_false, n_unstable_points, n_claimed]}` over the slice grids and the box samples of `truth`."""
    out = {}
    for f in sorted(truth.glob("slice_*.npz")):
        d = np.load(f)
        a, pair, lab = d["axis"], [int(i) for i in d["pair"]], d["labels"]
        G1, G2 = np.meshgrid(a, a, indexing="ij")
        X = np.zeros((G1.size, system.n))
        X[:, pair[0]], X[:, pair[1]] = G1.ravel(), G2.ravel()
        inside = region.contains(X)
        bad = lab.ravel() != 1
        out[f.stem] = [int(np.sum(inside & bad)), int(bad.sum()), int(inside.sum())]
    if (truth / "box.npz").exists():
        d = np.load(truth / "box.npz")
        inside, bad = region.contains(d["X"]), d["labels"] != 1
        out["box"] = [int(np.sum(inside & bad)), int(bad.sum()), int(inside.sum())]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case")
    ap.add_argument("truth", type=Path)
    ap.add_argument("regions", nargs="+", type=Path)
    ap.add_argument("--n", type=int, default=10_000)
    args = ap.parse_args()
    system = certroa.load_case(args.case)
    for path in args.regions:
        region = certroa.load_region(path)
        report = check_certifier(system, region, n=args.n, n_boundary=args.n // 5, seed=0)
        fi = false_inclusions(region, system, args.truth)
        print(json.dumps({"region": str(path), "status": region.status, "unstable": report.n_unstable,
                          "samples": int(report.labels.size), "false_inclusions": fi,
                          "total_false": sum(v[0] for v in fi.values())}))


if __name__ == "__main__":
    main()
