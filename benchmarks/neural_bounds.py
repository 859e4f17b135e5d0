"""Benchmark: the neural verifier's cell bounds, interval vs first-order Taylor models, with and without the
per-cell multipliers, on one stored certificate (same level, exclusion and domain; one run, ratios within it).

    OPENBLAS_NUM_THREADS=1 python benchmarks/neural_bounds.py --region tests/data/neural_case2_R08.npz --case case2

For each variant: verdict, cells examined, wall and CPU seconds of one `verify_level` call, and the cell rate.
Writes a markdown table to stdout (paste into benchmarks/results/neural.md).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import certroa
from certroa.certificates import (
    QuadraticCandidate,
    VerifierSettings,
    certificate_region,
    sep_neighbourhood,
    verify_level,
)
from certroa.certificates.neural import NeuralCandidate
from certroa.regions import QuadraticSublevel

VARIANTS = [  # (label, NeuralCandidate bounds, multipliers)
    ("interval, no multipliers (session 2)", "interval", False),
    ("interval + multipliers", "interval", True),
    ("Taylor models, no multipliers", "affine", False),
    ("Taylor models + multipliers (default)", "affine", True),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--region", required=True)
    ap.add_argument("--case", required=True)
    ap.add_argument("--max-cells", type=int, default=2_000_000)
    args = ap.parse_args()
    system, region = certroa.load_case(args.case), certroa.load_region(args.region)
    info = region.evidence["exclude"]
    # the exclusion must be a proven set (issue #14): the stored one is re-verified (not timed)
    P = QuadraticSublevel(np.asarray(info["P"]), info["c"]).P
    E = certificate_region(P, verify_level(system, QuadraticCandidate(P), float(info["c"]),
                                           exclude=sep_neighbourhood(system),
                                           settings=VerifierSettings(max_cells=args.max_cells)), method="exclusion")
    print(f"{args.case}, level {region.c:.4g}, domain half-width {float(np.max(region.hi)):.3g}, "
          f"max_cells {args.max_cells}\n")
    print("| bounds | status | cells | wall s | CPU s | cells / s |")
    print("|---|---|---|---|---|---|")
    for label, bounds, mult in VARIANTS:
        s = VerifierSettings(max_cells=args.max_cells, roundoff=1e-9, multipliers=mult)
        w, c = time.perf_counter(), time.process_time()
        v = verify_level(system, NeuralCandidate(region.net, bounds=bounds), region.c, exclude=E,
                         domain=(region.lo, region.hi), settings=s)
        w, c = time.perf_counter() - w, time.process_time() - c
        print(f"| {label} | {v.status} | {v.n_cells} | {w:.1f} | {c:.1f} | {v.n_cells / w:.0f} |", flush=True)


if __name__ == "__main__":
    main()
