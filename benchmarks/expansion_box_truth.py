"""A larger box truth for the readout's false inclusion: N uniform states of the window box, labelled by the oracle
with the run's proven core as the safe region (entering a proven set is stability).

    python benchmarks/expansion_box_truth.py case2 /tmp/s5c2 20000 /tmp/case2_box20k.npz

The npz (`X`, `labels`, `reasons`) is what `benchmarks/expansion_from_run.py --box` and
`benchmarks/expansion_readout.py` read (seed 4242: independent of every expansion and audit seed).
"""

import os
import sys
import time

import numpy as np
import torch

import certroa
from certroa.oracle import SimulationOracle
from certroa.pipeline.methods.proposed import choose_core
from certroa.regions import load_region


def main() -> None:
    torch.set_num_threads(1)
    case, run, N, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    system = certroa.load_case(case)
    regs = {m: load_region(f"{run}/regions/{m}.npz") for m in ("flow", "neural", "quadratic", "lqr")
            if os.path.exists(f"{run}/regions/{m}.npz")}
    _, core = choose_core(system, regs)
    w = system.evaluation.window
    X = np.random.default_rng(np.random.SeedSequence([4242, 7])).uniform(-w, w, (N, system.n))
    t0 = time.process_time()
    res = SimulationOracle(system).label(X, safe_region=core)
    np.savez(out, X=X, labels=np.asarray(res.labels), reasons=np.asarray(res.reasons))
    print(case, N, "stable", float(np.mean(res.labels)), res.reason_counts(), "cpu", time.process_time() - t0)


if __name__ == "__main__":
    main()
