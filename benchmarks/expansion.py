"""Benchmark of the probabilistic expansion: ROA size, queries, wall time, truth comparison.

    python benchmarks/expansion.py --case case1 --budget 50 --batch 5
    python benchmarks/expansion.py --case case2 --budget 220 --batch 10 --truth-grid 101
    python benchmarks/expansion.py --case case1 --budget 50 --alpha 1e-2 --tag alpha1e-2
    python benchmarks/expansion.py --case case1 --betas 2,3,4      # readout sensitivity to beta

Core: the verified SEP neighbourhood (`certroa.certificates.sep_neighbourhood`) unless `--core FILE` names a
saved verified region.  Truth: the `SimulationOracle` on a `grid x grid` lattice of every slice window
(cached under `--cache`).  Per slice: the readout's share of the window, the truth's share, the coverage
of the truth `|R & T| / |T|` and the false inclusion `|R & ~T| / |window|`, all on the truth lattice.
Writes `benchmarks/results/expansion_<tag>.json` (history included) and prints a summary.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

import certroa
from certroa.active import ExpansionSettings, build_readout, expand
from certroa.certificates import sep_neighbourhood
from certroa.oracle import SimulationOracle, slice_grid, truth_slice

RESULTS = Path(__file__).parent / "results"


def truth_maps(system, oracle, core, grid: int, cache: Path) -> dict:
    path = cache / f"truth_{system.name}_{grid}.npz"
    if path.exists():
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    maps = {f"{a}_{b}": truth_slice(oracle, system, (a, b), grid=grid, safe_region=core).labels
            for a, b in system.evaluation.slices}
    cache.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **maps)
    return maps


def compare(system, region, maps: dict) -> list[dict]:
    rows = []
    for a, b in system.evaluation.slices:
        T = maps[f"{a}_{b}"].ravel() == 1
        _, X = slice_grid(system, (a, b), int(np.sqrt(T.size)))
        R = region.contains(X)
        rows.append({"slice": f"x{a + 1},x{b + 1}", "claimed": 100 * R.mean(), "truth": 100 * T.mean(),
                     "coverage": 100 * (R & T).sum() / max(T.sum(), 1), "false_inclusion": 100 * (R & ~T).mean()})
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="case1")
    ap.add_argument("--budget", type=int, default=None)
    ap.add_argument("--batch", type=int, default=None)
    ap.add_argument("--alpha", type=float, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--history-every", type=int, default=1)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="any other ExpansionSettings field, e.g. --set fit_iters=30 (repeatable)")
    ap.add_argument("--betas", default="3", help="comma list: readouts of the final GP at these beta")
    ap.add_argument("--truth-grid", type=int, default=201)
    ap.add_argument("--core", default=None, help="saved verified region to grow (default: SEP neighbourhood)")
    ap.add_argument("--cache", default="/tmp/certroa_truth")
    ap.add_argument("--tag", default=None)
    ap.add_argument("--save", default=None, help="write the final readout region here (.npz)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    system = certroa.load_case(args.case)
    core = certroa.load_region(args.core) if args.core else sep_neighbourhood(system)
    over = {k: v for k, v in {"budget": args.budget, "batch": args.batch, "alpha": args.alpha, "seed": args.seed,
                              "history_every": args.history_every}.items() if v is not None}
    for item in args.set:
        name, value = item.split("=", 1)
        over[name] = json.loads(value)
    st = ExpansionSettings.from_system(system, **over)
    oracle = SimulationOracle(system)
    t0 = time.perf_counter()
    res = expand(system, core, oracle, st, progress=lambda r: print(
        f"round {r['round']:3d} queries {r['queries_used']:4d} points {r['points']:5d} "
        f"l={r['lengthscale']:.3f} s2={r['outputscale']:.3f} maxJ={r['max_J']} roa={r['roa_mean']} "
        f"t={r['seconds']:.0f}s", flush=True))
    wall = time.perf_counter() - t0
    t1 = time.perf_counter()
    maps = truth_maps(system, oracle, core, args.truth_grid, Path(args.cache))
    truth_s = time.perf_counter() - t1
    out = {"case": args.case, "settings": st.to_dict(), "queries": res.queries, "stop_reason": res.stop_reason,
           "wall_seconds": wall, "truth_seconds": truth_s, "truth_grid": args.truth_grid,
           "core": {"type": core.type_name, "name": core.name}, "history": res.history, "beta": {}}
    for beta in [float(b) for b in args.betas.split(",")]:
        ro = res.readout if beta == st.beta else build_readout(
            res.readout.posterior, core, system, replace(st, beta=beta), st.readout_base, st.readout_depth)
        rows = compare(system, ro, maps)
        roa = [100 * ro.slice_fraction(k, system.evaluation.window) for k in range(len(ro.pairs))]
        out["beta"][str(beta)] = {"roa_percent": roa, "roa_mean": float(np.mean(roa)), "slices": rows,
                                  "coverage_mean": float(np.mean([r["coverage"] for r in rows])),
                                  "false_max": float(max(r["false_inclusion"] for r in rows))}
        print(f"beta={beta}: ROA mean {np.mean(roa):.2f}% (paper floor per case), coverage of truth "
              f"{out['beta'][str(beta)]['coverage_mean']:.1f}%, max false inclusion "
              f"{out['beta'][str(beta)]['false_max']:.3f}% of the window")
        for r in rows:
            print("   {slice:8s} claimed {claimed:6.2f} truth {truth:6.2f} coverage {coverage:6.2f} "
                  "false {false_inclusion:.3f}".format(**r))
    tag = args.tag or args.case
    if args.save:
        res.readout.save(args.save)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"expansion_{tag}.json").write_text(json.dumps(out, indent=1, default=float))
    print(f"queries {res.queries}, wall {wall:.1f}s (+ truth {truth_s:.1f}s); wrote expansion_{tag}.json")


if __name__ == "__main__":
    main()
