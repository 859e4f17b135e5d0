"""Benchmark: the neural Lyapunov certificate (train + CEGIS + verified level) on the paper cases.

For each configuration: training and verification wall time, the verified level, and the ROA size of the
paper's metric (% of each 2-D slice window `[-w, w]^2`, other coordinates 0, inside the certified region, by
Monte Carlo with `system.evaluation.samples` seeded draws).  Regions are saved under `--out` and reloaded
before they are measured.

    OPENBLAS_NUM_THREADS=1 python benchmarks/neural.py --configs case1:paper case1:wide --out /tmp/certroa_neural

Configurations (`case:label`): see `CONFIGS`; every number there is a `NeuralSettings` field.  `caseN:default`
runs every default (R from the warm-start set and grown while the level is box-limited, the answer `S ∪ E`);
with `--warm optimised` it is the pipeline's path:

    OPENBLAS_NUM_THREADS=1 python benchmarks/neural.py --configs case2:default case3:default --warm optimised

`--warm-run RUN` takes the verified optimised quadratic of a `certroa run` directory of the same case instead (the
pipeline's path, without proving the quadratic again: in 6-D that proof alone is minutes).

Besides the slice means, `box` is the share of the whole window box `[-w, w]^n` inside the region (Monte Carlo,
`system.evaluation.samples` seeded draws).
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
from certroa.regions import QuadraticSublevel, Union

#: R, widths and budgets per configuration.  case1:paper is the paper preset (16 per layer, R = 0.5).
CONFIGS = {
    "case1:paper": dict(R=0.5, training="lyapunov", widths=(16, 16), cegis_rounds=4),
    "case1:wide": dict(R=1.0, training="lyapunov", widths=(16, 16), cegis_rounds=4),
    # the default before the by-dimension rule (session 5: 0.727 of the true ROA)
    "case1:lyapunov": dict(R=1.0, training="lyapunov", widths=(16, 16), steps=1500, cegis_rounds=6, R_rounds=3),
    "case2:base": dict(R=0.5, widths=(16, 16), levels=8, cegis_rounds=4, verify_max_cells=1_000_000, exclusion="sep"),
    "case3:base": dict(R=0.3, widths=(16, 16), levels=6, cegis_rounds=4, verify_max_cells=1_000_000, exclusion="sep"),
    # default exclusion "quadratic": the verified quadratic certificate of the warm start is excluded
    "case2:quad": dict(R=0.8, widths=(8, 8), steps=600, warm_steps=300, samples=4096, levels=5, cegis_rounds=2,
                       verify_max_cells=300_000, quadratic_max_cells=1_000_000),
    "case3:quad": dict(R=0.3, widths=(8, 8), steps=600, warm_steps=300, samples=4096, levels=5, cegis_rounds=1,
                       verify_max_cells=300_000, quadratic_max_cells=1_000_000),
    **{f"{c}:default": {} for c in ("case1", "case2", "case3")},
    **{f"{c}:crown": dict(bounds="crown") for c in ("case2", "case3")},
    # issue 17 item 3: the Zubov preset that verifies 0.907 of Case I's true ROA (benchmarks/results/neural_issue17.md);
    # since session 8 the default at n <= 2 (NeuralSettings.resolve, radius.initial), so `case1:default` runs it
    "case1:zubov15": dict(training="zubov", R=1.5, R_rounds=0, widths=(32, 32), steps=3000, cegis_rounds=2),
}
#: labels that apply to any case, e.g. `benchmarks/cases/smib_user.toml:default`
GENERIC = {"default": {}, "zubov": dict(training="zubov"), "lyapunov": dict(training="lyapunov")}


def box_percent(region, system, samples: int, seed: int) -> float:
    w = system.evaluation.window
    X = np.random.default_rng(seed).uniform(-w, w, (samples, system.n))
    return 100.0 * float(region.contains(X).mean())


def slice_percent(region, system, pair, samples: int, seed: int) -> float:
    w = system.evaluation.window
    rng = np.random.default_rng(seed)
    X = np.zeros((samples, system.n))
    X[:, list(pair)] = rng.uniform(-w, w, (samples, 2))
    return 100.0 * float(region.contains(X).mean())


def run(config: str, out: Path, seed: int, overrides: dict, warm: str = "lyapunov",
        warm_run: Path | None = None) -> dict:
    name, label = config.rsplit(":", 1)
    system = certroa.load_case(name)
    # any case (a name or a user's case file) with a generic label: `path/to/case.toml:default`
    kw = {**(CONFIGS[config] if config in CONFIGS else GENERIC[label]), **overrides}
    t0 = time.perf_counter()
    P = None
    if warm == "optimised":  # the pipeline's path: warm start (and default exclusion) from the optimised quadratic
        from certroa.certificates import lqr_matrix, optimise_quadratic

        P, _ = optimise_quadratic(system, lqr_matrix(system, "lyap"), seed=seed)
    exclude = None
    if warm_run is not None:  # the pipeline's path exactly: the run's verified optimised quadratic, reused as E
        from certroa.regions.trust import check

        exclude = certroa.load_region(warm_run / "regions" / "quadratic.npz")
        if not check(exclude, system).ok:
            raise SystemExit(f"{warm_run}/regions/quadratic.npz is not a verified region of {name}")
        P, warm = exclude.P, f"run:{warm_run}"
    stem = f"{Path(name).stem}_{label}"
    region = certify_neural(system, P=P, exclude=exclude, seed=seed, curve_path=out / f"{stem}_curve.npz", **kw)
    wall = time.perf_counter() - t0
    path = region.save(out / f"{stem}.npz")
    back = certroa.load_region(path)
    ev = back.evidence
    slices = {system.evaluation.slice_name(p): slice_percent(back, system, p, system.evaluation.samples, seed)
              for p in system.evaluation.slices}
    union = None
    if isinstance(back, Union):  # the default answer S ∪ E: its neural member S alone
        S = back.members[0] if ev.get("members", [None])[0] == "neural" else None
        alone = {system.evaluation.slice_name(p): (slice_percent(S, system, p, system.evaluation.samples, seed)
                                                   if S is not None else 0.0) for p in system.evaluation.slices}
        return {"config": config, "warm": warm, "status": back.status, "members": ev.get("members"),
                "neural_status": ev.get("neural_status"), "level": ev.get("level"), "R": ev.get("R"),
                "radius_rounds": ev.get("radius_rounds"), "train_s": ev.get("train_time_s"),
                "verify_s": ev.get("verify_time_s"), "train_cpu_s": ev.get("train_cpu_s"),
                "verify_cpu_s": ev.get("verify_cpu_s"), "exclusion_s": ev.get("exclusion_time_s"), "wall_s": wall,
                "slices": slices, "mean": float(np.mean(list(slices.values()))),
                "box": box_percent(back, system, system.evaluation.samples, seed),
                "neural_alone_mean": float(np.mean(list(alone.values()))),
                "warm_start_mean": float(np.mean([slice_percent(back.members[-1], system, p,
                                                                system.evaluation.samples, seed)
                                                  for p in system.evaluation.slices])),
                "history": (S.evidence.get("history") if S is not None else ev.get("neural_attempt"))}
    if ev.get("exclude", {}).get("type") == "quadratic_sublevel":  # S and E are both verified: S ∪ E is in the ROA
        E = QuadraticSublevel(np.asarray(ev["exclude"]["P"]), ev["exclude"]["c"])
        both = Union([back, E]) if back.kind == "verified" else E
        union = {system.evaluation.slice_name(p): slice_percent(both, system, p, system.evaluation.samples, seed)
                 for p in system.evaluation.slices}
    return {"config": config, "warm": warm, "status": back.status, "level": ev["level"], "c_star": ev["c_star"],
            "inside_ball": ev["inside_ball"], "R": ev["R"], "widths": ev["widths"], "train_s": ev["train_time_s"],
            "verify_s": ev["verify_time_s"], "train_cpu_s": ev["train_cpu_s"],
            "verify_cpu_s": ev["verify_cpu_s"], "wall_s": wall, "cells": ev["cells"], "slices": slices,
            "mean": float(np.mean(list(slices.values()))),
            "union_with_exclusion": union,
            "union_mean": None if union is None else float(np.mean(list(union.values()))),
            "exclusion_s": ev.get("exclusion_time_s"), "history": ev["history"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS))
    ap.add_argument("--out", type=Path, default=Path("/tmp/certroa_neural"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--warm", choices=["lyapunov", "optimised"], default="lyapunov",
                    help="warm-start P: Lyapunov function of A, or the optimised quadratic (optimise_quadratic)")
    ap.add_argument("--warm-run", type=Path, default=None,
                    help="a `certroa run` directory of the same case: its verified quadratic region is the warm "
                         "start and the exclusion (the pipeline's path without re-proving the quadratic)")
    ap.add_argument("--set", nargs="*", default=[], help="NeuralSettings overrides, key=json-value")
    args = ap.parse_args()
    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    overrides = {k: json.loads(v) for k, v in (s.split("=", 1) for s in args.set)}
    for config in args.configs:
        row = run(config, args.out, args.seed, overrides, args.warm, args.warm_run)
        print(json.dumps({k: v for k, v in row.items() if k != "history"}, default=float))
        with open(args.out / "results.jsonl", "a") as fh:
            fh.write(json.dumps(row, default=float) + "\n")


if __name__ == "__main__":
    main()
