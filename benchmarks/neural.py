"""Benchmark: the neural Lyapunov certificate (train + CEGIS + verified level) on the paper cases.

For each configuration: training and verification wall time, the verified level, and the ROA size of the
paper's metric (% of each 2-D slice window `[-w, w]^2`, other coordinates 0, inside the certified region, by
Monte Carlo with `system.evaluation.samples` seeded draws).  Regions are saved under `--out` and reloaded
before they are measured.

    OPENBLAS_NUM_THREADS=1 python benchmarks/neural.py --configs case1:paper case1:wide --out /tmp/certroa_neural

Configurations (`case:label`): see `CONFIGS`; every number there is a `NeuralSettings` field.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

import certroa
from certroa.certificates.neural import certify_neural

#: R, widths and budgets per configuration.  case1:paper is the paper preset (16 per layer, R = 0.5).
CONFIGS = {
    "case1:paper": dict(R=0.5, widths=(16, 16), cegis_rounds=4),
    "case1:wide": dict(R=1.0, widths=(16, 16), cegis_rounds=4),
    "case2:base": dict(R=0.5, widths=(16, 16), levels=8, cegis_rounds=4, verify_time_limit=300.0),
    "case3:base": dict(R=0.3, widths=(16, 16), levels=6, cegis_rounds=4, verify_time_limit=240.0),
}


def slice_percent(region, system, pair, samples: int, seed: int) -> float:
    w = system.evaluation.window
    rng = np.random.default_rng(seed)
    X = np.zeros((samples, system.n))
    X[:, list(pair)] = rng.uniform(-w, w, (samples, 2))
    return 100.0 * float(region.contains(X).mean())


def run(config: str, out: Path, seed: int, overrides: dict) -> dict:
    name = config.split(":")[0]
    system = certroa.load_case(name)
    kw = {**CONFIGS[config], **overrides}
    t0 = time.perf_counter()
    region = certify_neural(system, seed=seed, curve_path=out / f"{config.replace(':', '_')}_curve.npz", **kw)
    wall = time.perf_counter() - t0
    path = region.save(out / f"{config.replace(':', '_')}.npz")
    back = certroa.load_region(path)
    ev = back.evidence
    slices = {system.evaluation.slice_name(p): slice_percent(back, system, p, system.evaluation.samples, seed)
              for p in system.evaluation.slices}
    return {"config": config, "status": back.status, "level": ev["level"], "c_star": ev["c_star"],
            "inside_ball": ev["inside_ball"], "R": ev["R"], "widths": ev["widths"], "train_s": ev["train_time_s"],
            "verify_s": ev["verify_time_s"], "train_cpu_s": ev["train_cpu_s"],
            "verify_cpu_s": ev["verify_cpu_s"], "wall_s": wall, "cells": ev["cells"], "slices": slices,
            "mean": float(np.mean(list(slices.values()))), "history": ev["history"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS))
    ap.add_argument("--out", type=Path, default=Path("/tmp/certroa_neural"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--set", nargs="*", default=[], help="NeuralSettings overrides, key=json-value")
    args = ap.parse_args()
    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    overrides = {k: json.loads(v) for k, v in (s.split("=", 1) for s in args.set)}
    for config in args.configs:
        row = run(config, args.out, args.seed, overrides)
        print(json.dumps({k: v for k, v in row.items() if k != "history"}, default=float))
        with open(args.out / "results.jsonl", "a") as fh:
            fh.write(json.dumps(row, default=float) + "\n")


if __name__ == "__main__":
    main()
