"""Exhaustive grid simulation, the paper's brute-force reference: one oracle simulation per grid point.

At resolution h the window `[-w, w]` has `k = round(2w / h)` points per axis (paper: h = 0.05, 40^2 = 1600
simulations for Case I; 32^4 ~ 1e6 for Case II; 32^6 ~ 1e9 for Case III).  This module simulates every point of
each 2-D slice grid (k^2 per slice: the ROA size per slice, the same metric as the other methods) and, when
`k^n <= max_full`, the full n-D grid too; otherwise it reports the count and the time it would take at the
measured rate.
"""

from __future__ import annotations

import sys
import time

import numpy as np

import certroa
from certroa.evaluation import Slice, TruthMap, compare_labels, slices_of
from certroa.oracle import SimulationOracle


def run(case: str = "case1", h: float = 0.05, max_full: int = 20_000, seed: int = 0, smoke: bool = False) -> dict:
    """Label every grid point; returns `{"method", "case", "slices", "mean_pct", "simulations", "full_grid"}`."""
    import torch

    torch.set_num_threads(1)
    if smoke:
        h = max(h, 0.2)
    system = certroa.load_case(case)
    oracle = SimulationOracle(system)
    slices = slices_of(system)
    w = slices[0].window
    k = int(round(2 * w / h))
    t0 = time.perf_counter()
    out, sims = {}, 0
    for sl in slices:
        axis = sl.axis(k)  # cell centres at spacing h
        labels = oracle.label(sl.grid(axis)).labels.reshape(k, k)
        out[sl.name] = TruthMap(sl, axis, labels).truth_pct
        sims += k * k
    rate = sims / (time.perf_counter() - t0)
    full = {"points": k ** system.n, "simulated": False, "seconds_estimate": k ** system.n / rate}
    if k ** system.n <= max_full:
        axes = np.meshgrid(*[Slice((0, 1), 2, w).axis(k)] * system.n, indexing="ij")
        X = np.column_stack([a.ravel() for a in axes])
        lab = oracle.label(X).labels
        full.update(simulated=True, stable_pct=compare_labels(np.ones(len(X), bool), lab).truth_pct)
    return {"method": "grid_simulation", "case": case, "status": "reference", "slices": out,
            "mean_pct": float(np.mean(list(out.values()))), "queries": sims, "simulations": sims, "h": h,
            "k": k, "full_grid": full, "seconds": time.perf_counter() - t0}


if __name__ == "__main__":
    r = run(sys.argv[1] if len(sys.argv) > 1 else "case1")
    f = r["full_grid"]
    print(f"grid simulation on {r['case']} (h = {r['h']}, {r['k']} points per axis): {r['simulations']} slice "
          f"simulations, mean ROA size {r['mean_pct']:.2f}%; full {r['k']}^n grid = {f['points']:.3g} simulations "
          f"({'done' if f['simulated'] else 'not run'}, ~{f['seconds_estimate']:.3g} s at the measured rate)")
