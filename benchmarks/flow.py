"""Flow certificate benchmark: coverage of the oracle's truth, false inclusion, boxes per second, CPU time.

    nice python benchmarks/flow.py case1 --K tests/data/neural_case1_R1.npz --set max_depth=6 --md
    nice python benchmarks/flow.py case2 --K tests/data/neural_case2.npz --set max_depth=4
    nice python benchmarks/flow.py pendulum --K sep --set grid=8 --set max_depth=5

For every slice: the truth map (oracle, `--grid` x `--grid`, cached in `--truth-dir`), the verified region's
coverage of the true ROA, K's own coverage and the number of grid states claimed that the oracle labels unstable
(false inclusion); then the box-volume share on `--box-samples` uniform oracle-labelled samples of the window box,
and, per round, the coverage against the number of boxes integrated.  Writes a JSON file; `--md` appends a
markdown row to `benchmarks/results/flow.md`.  Timings are wall and process CPU seconds of `certify_flow`.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from datetime import date
from pathlib import Path

import casadi as ca
import numpy as np

import certroa
from certroa.certificates import sep_neighbourhood
from certroa.certificates.flow import FlowSettings, certify_flow
from certroa.evaluation import Slice, compare_labels, compare_slice
from certroa.evaluation.truth import TruthMap
from certroa.oracle import SimulationOracle, truth_slice
from certroa.oracle.truth import box_samples
from certroa.systems import EvaluationSettings, generic


def load_system(name: str):
    if name == "pendulum":  # generic 2-D system: damped pendulum, saddles at (+-pi, 0)
        return generic(lambda x: ca.vertcat(x[1], -ca.sin(x[0]) - 0.5 * x[1]), 2, name="pendulum",
                       evaluation=EvaluationSettings(window=2.5, samples=100_000))
    return certroa.load_case(name)


def truth(system, oracle, pair, grid, cache: Path, K) -> TruthMap:
    sl = Slice(pair, system.n, system.evaluation.window)
    path = cache / f"{system.name}_{sl.name}_{grid}.npz"
    if path.exists():
        return TruthMap.from_npz(path, sl)
    tm = truth_slice(oracle, system, pair, grid=grid, safe_region=K)
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, labels=tm.labels, axis=tm.axis)
    return TruthMap.from_npz(path, sl)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("--K", default="sep", help="region file of a verified K, or 'sep'")
    ap.add_argument("--set", action="append", default=[], help="FlowSettings override key=value")
    ap.add_argument("--grid", type=int, default=101)
    ap.add_argument("--box-samples", type=int, default=2000)
    ap.add_argument("--truth-dir", default="/tmp/certroa_truth")
    ap.add_argument("--out", default=None)
    ap.add_argument("--md", action="store_true")
    ap.add_argument("--slices", default="all", help="'all' or names such as x1,x3;x2,x4 (a quick partial run)")
    args = ap.parse_args()
    system = load_system(args.case)
    K = sep_neighbourhood(system) if args.K == "sep" else certroa.load_region(args.K)
    over = {k: json.loads(v) for k, v in (s.split("=", 1) for s in args.set)}
    settings = FlowSettings(**over)
    oracle = SimulationOracle(system)
    t0, c0 = time.perf_counter(), time.process_time()
    pairs = list(system.evaluation.slices) if args.slices == "all" else [
        tuple(int(v[1:]) - 1 for v in name.split(",")) for name in args.slices.split(";")]
    region = certify_flow(system, K, settings, slices=pairs)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    rows, cache = [], Path(args.truth_dir)
    for pair in pairs:
        tm = truth(system, oracle, pair, args.grid, cache, K)
        c, ck = compare_slice(region, tm), compare_slice(region.core, tm)
        rows.append({"slice": tm.slice.name, "truth_pct": c.truth_pct, "coverage_pct": c.coverage_pct,
                     "K_coverage_pct": ck.coverage_pct, "claimed_pct": c.claimed_pct, "n_false": c.n_false})
    Xb = box_samples(system, args.box_samples, seed=123)
    lab = oracle.label(Xb, safe_region=K).labels
    cb, cbk = compare_labels(region.contains(Xb), lab), compare_labels(K.contains(Xb), lab)
    st = region.evidence["stats"]
    doc = {"case": system.name, "K": args.K, "settings": settings.to_dict(), "wall_s": wall, "cpu_s": cpu,
           "boxes_integrated": st["integrated"], "boxes_proven": region.n_boxes, "stats": st,
           "boxes_per_cpu_s": st["integrated"] / cpu, "slices": rows,
           "mean_coverage_pct": float(np.mean([r["coverage_pct"] for r in rows])),
           "mean_K_coverage_pct": float(np.mean([r["K_coverage_pct"] for r in rows])),
           "n_false_total": int(sum(r["n_false"] for r in rows)),
           "box": {"truth_pct": cb.truth_pct, "coverage_pct": cb.coverage_pct, "K_coverage_pct": cbk.coverage_pct,
                   "n_false": cb.n_false, "samples": args.box_samples},
           "machine": f"{platform.node()} {platform.processor() or platform.machine()}, 2 cores (shared)",
           "date": str(date.today())}
    print(json.dumps({k: v for k, v in doc.items() if k not in ("settings", "stats")}, indent=1))
    out = Path(args.out or f"benchmarks/results/flow_{system.name}.json")
    out.write_text(json.dumps(doc, indent=1))
    region.save(out.with_suffix(".npz"))
    if args.md:
        with open("benchmarks/results/flow.md", "a") as f:
            f.write(f"| {system.name} | {args.K} | {args.slices} | {' '.join(args.set)} | "
                    f"{doc['mean_coverage_pct']:.1f} | "
                    f"{doc['mean_K_coverage_pct']:.1f} | {doc['n_false_total']} | {cb.coverage_pct:.1f} "
                    f"({cbk.coverage_pct:.1f}) | {cb.n_false} | {st['integrated']} | {cpu:.0f} | {wall:.0f} |\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
