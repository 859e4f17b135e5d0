"""Benchmark of the probabilistic expansion: coverage of the true ROA against queries, on the slices and in the box.

    python benchmarks/expansion.py --case case1 --core /tmp/expand_cores/case1/regions/neural.npz
    python benchmarks/expansion.py --case case2 --core quadratic.npz --preset paper --seed 1 --tag case2_paper_s1
    python benchmarks/expansion.py --case benchmarks/cases/vanderpol.toml --core sep --audit 13816

Core: `--core FILE[,FILE...]` saved verified regions (several: their `Union`, the largest proven region), or
`sep` (the foundation's SEP neighbourhood).  Truth (cached under `--cache`; the oracle's early exit only into
the SEP neighbourhood, never into a region under test): the `SimulationOracle` on a `grid x grid` lattice of
every slice window and on `--truth-box` uniform samples of the window box.  At every measured round
(`history_every`) and at the end: per slice the coverage of the truth `|R & T| / |T|` and the false inclusion
`|R & ~T| / |window|`; in the box the same on the box samples.  `--audit N`: the Clopper-Pearson bound of the
final readout's unstable fraction from N fresh uniform samples of it (`certroa.evaluation.audit`).
Writes `benchmarks/results/expansion_<tag>.json` (curve, settings, timings: wall and CPU) and prints a summary.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import torch

import certroa
from certroa.active import ExpansionSettings, expand
from certroa.certificates import sep_neighbourhood
from certroa.evaluation import compare_labels
from certroa.evaluation.audit import audit_region
from certroa.oracle import SimulationOracle, box_samples, slice_grid, truth_slice
from certroa.regions import Union

RESULTS = Path(__file__).parent / "results"


def load_truth(system, oracle, grid: int, box: int, cache: Path) -> dict:
    """`{"slices": {(a, b): labels (grid*grid,)}, "box_X": (box, n), "box_y": (box,)}`, cached on disk."""
    cache.mkdir(parents=True, exist_ok=True)
    key = f"{system.name}_{system.fingerprint[:10]}"
    path = cache / f"{key}_g{grid}_b{box}.npz"
    if path.exists():
        with np.load(path) as z:
            return {"slices": {tuple(p): z[f"s{p[0]}_{p[1]}"] for p in system.evaluation.slices},
                    "box_X": z["box_X"], "box_y": z["box_y"]}
    safe = sep_neighbourhood(system)
    sl = {tuple(p): truth_slice(oracle, system, tuple(p), grid=grid, safe_region=safe).labels.ravel()
          for p in system.evaluation.slices}
    X = box_samples(system, box, seed=12345)
    y = oracle.label(X, safe_region=safe).labels
    np.savez_compressed(path, box_X=X, box_y=y, **{f"s{a}_{b}": v for (a, b), v in sl.items()})
    return {"slices": sl, "box_X": X, "box_y": y}


def compare(system, region, truth: dict, grid: int) -> dict:
    """Slice and box comparison of `region` with the truth (means over slices, worst slice false inclusion)."""
    rows = []
    w1 = np.ones(grid)
    w1[[0, -1]] = 0.5  # trapezoid weights of the edge-to-edge truth grid (as `TruthMap.weights`)
    W = np.outer(w1, w1).ravel()
    for (a, b), lab in truth["slices"].items():
        _, X = slice_grid(system, (a, b), grid)
        c = compare_labels(region.contains(X), lab, W)
        rows.append({"slice": f"x{a + 1},x{b + 1}", **c.to_dict()})
    box = compare_labels(region.contains(truth["box_X"]), truth["box_y"]).to_dict()
    return {"slices": rows, "slice_coverage": float(np.mean([r["coverage_pct"] for r in rows])) / 100,
            "slice_claimed_pct": float(np.mean([r["claimed_pct"] for r in rows])),
            "slice_false_max_pct": float(max(r["false_inclusion_pct"] for r in rows)),
            "box": box, "box_coverage": box["coverage_pct"] / 100, "box_false_pct": box["false_inclusion_pct"]}


def load_core(system, spec: str):
    if spec == "sep":
        return sep_neighbourhood(system)
    regions = [certroa.load_region(p) for p in spec.split(",")]
    if len(regions) == 1:
        return regions[0]
    return Union(regions, name="union_core", kind="verified", status="verified")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="case1")
    ap.add_argument("--core", default="sep")
    ap.add_argument("--preset", default="default", choices=["default", "paper"])
    ap.add_argument("--budget", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--history-every", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="any other ExpansionSettings field, e.g. --set alpha=1e-5 (repeatable; JSON values)")
    ap.add_argument("--truth-grid", type=int, default=101)
    ap.add_argument("--truth-box", type=int, default=4000)
    ap.add_argument("--audit", type=int, default=0, help="audit samples of the final readout (0: no audit)")
    ap.add_argument("--cache", default="/tmp/expand_truth")
    ap.add_argument("--tag", default=None)
    ap.add_argument("--save", default=None, help="write the final readout region here (.npz)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    system = certroa.load_case(args.case)
    core = load_core(system, args.core)
    over = {"preset": args.preset, "seed": args.seed, "history_every": args.history_every, "budget": args.budget,
            "history_samples": 0}
    for item in args.set:
        name, value = item.split("=", 1)
        over[name] = json.loads(value)
    st = ExpansionSettings.from_system(system).override(**over)
    oracle = SimulationOracle(system)
    t0 = time.perf_counter()
    truth = load_truth(system, oracle, args.truth_grid, args.truth_box, Path(args.cache))
    truth_s = time.perf_counter() - t0
    curve, measure_s, measure_cpu = [], [0.0], [0.0]

    def observe(row, readout):
        m0, c0 = time.perf_counter(), time.process_time()
        c = compare(system, readout, truth, args.truth_grid)
        measure_s[0] += time.perf_counter() - m0
        measure_cpu[0] += time.process_time() - c0
        curve.append({"queries": row["queries_used"], "slice_coverage": c["slice_coverage"],
                      "box_coverage": c["box_coverage"], "slice_false_max_pct": c["slice_false_max_pct"],
                      "box_false_pct": c["box_false_pct"], "points": row["points"]})
        print(f"  q={row['queries_used']:4d} pts={row['points']:6d} l={np.round(row['lengthscales'], 3).tolist()} "
              f"s2={row['outputscale']:.3f} slice cov {c['slice_coverage']:.3f} box cov {c['box_coverage']:.3f} "
              f"false slice {c['slice_false_max_pct']:.3f}% box {c['box_false_pct']:.3f}%  "
              f"t={row['seconds']:.0f}s", flush=True)

    t1, c1 = time.perf_counter(), time.process_time()
    res = expand(system, core, oracle, st, observe=observe)
    wall, cpu = time.perf_counter() - t1 - measure_s[0], time.process_time() - c1
    final = compare(system, res.readout, truth, args.truth_grid)
    out = {"case": system.name, "core": {"spec": args.core, "type": core.type_name}, "preset": st.preset,
           "settings": st.to_dict(), "queries": res.queries, "stop_reason": res.stop_reason,
           "expand_wall_s": wall, "expand_cpu_s_incl_measure": cpu, "measure_wall_s": measure_s[0],
           "expand_cpu_s": cpu - measure_cpu[0],
           "truth_wall_s": truth_s, "truth": {"grid": args.truth_grid, "box": args.truth_box,
                                              "box_stable_pct": 100 * float(np.mean(truth["box_y"] == 1))},
           "final": final, "curve": curve, "machine": platform.machine(), "date": time.strftime("%Y-%m-%d"),
           "history": [{k: v for k, v in h.items() if k != "labels"} for h in res.history]}
    if args.audit:
        a0 = time.perf_counter()
        aud = audit_region(res.readout, oracle, args.audit, seed=987_654 + args.seed,
                           safe_region=sep_neighbourhood(system))
        out["audit"] = {**aud.to_dict(), "wall_s": time.perf_counter() - a0}
        print(f"audit: {aud.summary()}")
    print(f"{system.name} [{st.preset}] queries {res.queries}: slice coverage {final['slice_coverage']:.3f}, "
          f"box coverage {final['box_coverage']:.3f}, worst slice false {final['slice_false_max_pct']:.3f}%, "
          f"box false {final['box_false_pct']:.3f}%; expand {wall:.0f} s wall (CPU {cpu - measure_cpu[0]:.0f} s, "
          f"{cpu:.0f} s incl. measuring)")
    tag = args.tag or f"{system.name}_{st.preset}_s{args.seed}"
    if args.save:
        res.readout.save(args.save)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"expansion_{tag}.json").write_text(json.dumps(out, indent=1, default=float))
    print(f"wrote benchmarks/results/expansion_{tag}.json")


if __name__ == "__main__":
    main()
