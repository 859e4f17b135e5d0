"""Benchmark: CPU per cell of one neural verifier call (and, with --profile, where it goes).

Re-runs `verify_level` on a `certroa run` directory's stored neural certificate (its network, level and domain box,
the run's verified quadratic as the exclusion E) with a cell budget, and prints the verdict's cell counts and the
process CPU seconds.  Run it with two checkouts on PYTHONPATH, back to back, to compare per-cell speed on the same
cells (benchmarks/results/neural_issue17.md, session 10):

    OPENBLAS_NUM_THREADS=1 PYTHONPATH=CHECKOUT python benchmarks/neural_profile.py case2 RUN --cells 100000
    OPENBLAS_NUM_THREADS=1 python benchmarks/neural_profile.py case2 RUN --cells 200000 --profile
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import time
from pathlib import Path

import torch

import certroa
from certroa.certificates.neural.candidate import NeuralCandidate
from certroa.certificates.verifier import verify_level
from certroa.settings import VerifierSettings
from certroa.threads import single_threaded


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case")
    ap.add_argument("run", type=Path, help="a `certroa run` directory with regions/neural.npz and quadratic.npz")
    ap.add_argument("--cells", type=int, default=100_000, help="the verifier's cell budget")
    ap.add_argument("--bounds", default="crown")
    ap.add_argument("--profile", action="store_true", help="print the cProfile table (process time)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    system = certroa.load_case(args.case)
    U = certroa.load_region(args.run / "regions" / "neural.npz")
    S = U.members[0] if hasattr(U, "members") else U  # the default answer S ∪ E: its neural member
    E = certroa.load_region(args.run / "regions" / "quadratic.npz")
    cand = NeuralCandidate(S.net, bounds=args.bounds)
    vs = VerifierSettings(max_cells=args.cells, roundoff=1e-9)  # certify_neural's settings
    pr = cProfile.Profile(time.process_time) if args.profile else None
    with single_threaded(blas=True):
        t = time.process_time()
        if pr:
            pr.enable()
        v = verify_level(system, cand, S.c, exclude=E, domain=(S.lo, S.hi), settings=vs)
        if pr:
            pr.disable()
        cpu = time.process_time() - t
    print(json.dumps({"module": certroa.__file__, "status": v.status, "cells": v.n_cells, "proven": v.n_proven,
                      "outside": v.n_outside, "excluded": v.n_excluded, "depth": v.depth_reached, "cpu_s": cpu}))
    if pr:
        pstats.Stats(pr).sort_stats("tottime").print_stats(25)


if __name__ == "__main__":
    main()
