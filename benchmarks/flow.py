"""Flow certificate benchmark: coverage of the oracle's truth, false inclusion, box metrics, boxes per second.

    certroa run case2 --methods lqr,quadratic,neural --out /tmp/run2 --no-figures     # the verified regions K
    nice python benchmarks/flow.py case2 --K run:/tmp/run2 --md
    nice python benchmarks/flow.py vdp --K sep          # generic 2-D: reversed Van der Pol; also lossy2, pendulum
    nice python benchmarks/flow.py pendulum --K sep --md
    nice python benchmarks/flow.py case2 --K run:/tmp/run2 --points 500 --soundness 10000 --md

`--K`: `run:DIR` (the union of the trusted regions of a `certroa run` directory, as the pipeline's flow method
takes it), or comma-separated region files with their proof records (or `sep`, the SEP ellipsoid), united.
Settings: the case's `[flow]` settings (`FlowSettings.from_system`; None fields resolved by dimension) with
`--set key=value` overrides.  Reported:

* slice metric: for every slice, the truth map (oracle, `--grid` x `--grid`, cached in `--truth-dir`), the
  verified region's coverage of the true ROA, K's own coverage and the number of grid states claimed that the
  oracle labels unstable (false inclusion); the per-round history gives coverage against boxes integrated;
* `--set window_box=true` adds the window 2^n-tree (`box_grid`, `box_depth`), as the pipeline's flow method does;
* box metric of the region: the share of `--box-samples` uniform oracle-labelled samples of `[-w, w]^n` (seed
  123) that the region contains (slice boxes are thin: this is essentially K's share);
* point-box metric (`--points N`): a separate run that certifies a box around each of N other uniform samples
  (seed 7; `point_width`, `point_depth`), and reports the share of the oracle-stable ones that are proven (in
  K or in their box): the share of the true ROA in the window box that the flow certificate proves on demand;
* soundness sweep (`--soundness N`): N states drawn from the proven boxes (a box uniformly, then a point
  uniformly in it), labelled by the oracle; contradictions are re-simulated at rtol 1e-12 (`resimulate.py`).

Timings: process CPU seconds and wall seconds of `certify_flow` (the probe's oracle calls included); the machine
is shared, so wall times are provisional.  Writes a JSON file; `--md` appends rows to benchmarks/results/flow.md;
`--fig` draws coverage against boxes (benchmarks/results/flow_coverage.png, from the JSON files given).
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
from certroa.certificates.flow import FlowCertified, FlowSettings, certify_flow
from certroa.certificates.flow.resimulate import resimulate
from certroa.evaluation import Slice, compare_labels, compare_slice
from certroa.evaluation.truth import TruthMap
from certroa.oracle import SimulationOracle, truth_slice
from certroa.oracle.truth import box_samples
from certroa.pipeline.methods.flow import flow_core
from certroa.regions import Union
from certroa.systems import EvaluationSettings, generic

#: lossy two-machine system in the relative angle: M x1'' + D x1' = P - C - B sin(x1 + ds - g) with the transfer
#: conductance's angle g (a non-gradient field); SEP shifted to the origin, ds = g + arcsin((P - C) / B)
LOSSY = {"M": 1.0, "D": 0.4, "P": 0.8, "C": 0.1, "B": 1.2, "g": 0.15}


def lossy_two_machine():
    p = LOSSY
    ds = p["g"] + np.arcsin((p["P"] - p["C"]) / p["B"])
    return generic(lambda x: ca.vertcat(x[1], (p["P"] - p["C"] - p["B"] * ca.sin(x[0] + ds - p["g"])
                                               - p["D"] * x[1]) / p["M"]), 2, name="lossy2",
                   evaluation=EvaluationSettings(window=3.0, samples=100_000))


def load_system(name: str):
    """A shipped case by name, or one of the generic 2-D systems (nothing in certroa knows them)."""
    if name == "pendulum":  # generic 2-D system: damped pendulum, saddles at (+-pi, 0)
        return generic(lambda x: ca.vertcat(x[1], -ca.sin(x[0]) - 0.5 * x[1]), 2, name="pendulum",
                       evaluation=EvaluationSettings(window=2.5, samples=100_000))
    if name == "vdp":  # reversed-time Van der Pol (mu = 1): the ROA is the inside of an unstable limit cycle
        return generic(lambda x: ca.vertcat(-x[1], x[0] + (x[0] ** 2 - 1.0) * x[1]), 2, name="vdp",
                       evaluation=EvaluationSettings(window=3.0, samples=100_000))
    if name == "lossy2":
        return lossy_two_machine()
    return certroa.load_case(name)


def load_K(system, spec: str):
    if spec.startswith("run:"):
        regions = {p.stem: certroa.load_region(p) for p in sorted(Path(spec[4:], "regions").glob("*.npz"))}
        return flow_core(system, regions)[1]
    parts = [sep_neighbourhood(system) if p == "sep" else certroa.load_region(p) for p in spec.split(",")]
    if len(parts) == 1:
        return parts[0]
    return Union.of_verified(parts, system, name="K")


def truth(system, oracle, pair, grid, cache: Path, K) -> TruthMap:
    sl = Slice(pair, system.n, system.evaluation.window)
    path = cache / f"{system.name}_{sl.name}_{grid}.npz"
    if path.exists():
        return TruthMap.from_npz(path, sl)
    tm = truth_slice(oracle, system, pair, grid=grid, safe_region=K)
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, labels=tm.labels, axis=tm.axis)
    return TruthMap.from_npz(path, sl)


def timed(fn):
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def soundness(system, region, K, count: int, seed: int = 11) -> dict:
    lo, hi = region.boxes["lo"], region.boxes["hi"]
    if lo.shape[0] == 0:
        return {"samples": 0, "unstable": 0}
    rng = np.random.default_rng(seed)
    k = rng.integers(0, lo.shape[0], count)
    X = rng.uniform(lo[k], hi[k])
    lab = SimulationOracle(system).label(X, safe_region=K).labels
    bad = np.flatnonzero(lab == 0)
    out = {"samples": int(count), "unstable": int(bad.size)}
    if bad.size:
        out["resimulated"] = resimulate(system, X[bad[:50]], K).summary()
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("--K", default="sep", help="comma-separated verified region files, or 'sep'")
    ap.add_argument("--set", action="append", default=[], help="FlowSettings override key=value")
    ap.add_argument("--grid", type=int, default=101)
    ap.add_argument("--box-samples", type=int, default=2000)
    ap.add_argument("--points", type=int, default=0, help="point-box metric on this many uniform samples")
    ap.add_argument("--soundness", type=int, default=0, help="states drawn from the proven boxes and labelled")
    ap.add_argument("--truth-dir", default="/tmp/certroa_truth")
    ap.add_argument("--out", default=None)
    ap.add_argument("--md", action="store_true")
    ap.add_argument("--tag", default="")
    ap.add_argument("--slices", default="all", help="'all', 'none' (box metrics only) or names such as x1,x3;x2,x4")
    args = ap.parse_args()
    system = load_system(args.case)
    K = load_K(system, args.K)
    over = {k: json.loads(v) for k, v in (s.split("=", 1) for s in args.set)}
    settings = FlowSettings.from_system(system).replace(**over) if over else FlowSettings.from_system(system)
    oracle = SimulationOracle(system)
    pairs = list(system.evaluation.slices) if args.slices == "all" else [] if args.slices == "none" else [
        tuple(int(v[1:]) - 1 for v in name.split(",")) for name in args.slices.split(";")]
    region, wall, cpu = timed(lambda: certify_flow(system, K, settings, slices=pairs, box=settings.window_box))
    rows, cache = [], Path(args.truth_dir)
    maps = [truth(system, oracle, pair, args.grid, cache, K) for pair in pairs]
    for tm in maps:
        c, ck = compare_slice(region, tm), compare_slice(region.core, tm)
        rows.append({"slice": tm.slice.name, "truth_pct": c.truth_pct, "coverage_pct": c.coverage_pct,
                     "K_coverage_pct": ck.coverage_pct, "claimed_pct": c.claimed_pct, "n_false": c.n_false})
    st, ev = region.evidence["stats"], region.evidence
    Xb = box_samples(system, args.box_samples, seed=123)
    lab = oracle.label(Xb, safe_region=K).labels
    history = []
    for h in ev["history"]:
        part = FlowCertified(K, {k: v[:h["boxes"]] for k, v in region.boxes.items()})
        cov = [compare_slice(part, tm).coverage_pct for tm in maps]
        history.append({**h, "coverage_pct": float(np.mean(cov)) if cov else None,
                        "box_coverage_pct": compare_labels(part.contains(Xb), lab).coverage_pct})
    cb, cbk = compare_labels(region.contains(Xb), lab), compare_labels(K.contains(Xb), lab)
    doc = {"case": system.name, "K": args.K, "tag": args.tag, "settings": ev["settings"], "wall_s": wall,
           "cpu_s": cpu, "boxes_integrated": st["integrated"], "boxes_proven": region.n_boxes, "stats": st,
           "boxes_per_cpu_s": st["integrated"] / cpu, "box_steps_per_cpu_s": st["box_steps"] / cpu,
           "slices": rows, "history": history,
           "mean_coverage_pct": float(np.mean([r["coverage_pct"] for r in rows])) if rows else None,
           "min_coverage_pct": float(np.min([r["coverage_pct"] for r in rows])) if rows else None,
           "mean_K_coverage_pct": float(np.mean([r["K_coverage_pct"] for r in rows])) if rows else None,
           "n_false_total": int(sum(r["n_false"] for r in rows)),
           "box": {"truth_pct": cb.truth_pct, "coverage_pct": cb.coverage_pct, "K_coverage_pct": cbk.coverage_pct,
                   "n_false": cb.n_false, "samples": args.box_samples},
           "machine": f"{platform.node()} {platform.processor() or platform.machine()}, 2 cores (shared)",
           "date": str(date.today())}
    if args.points:
        Xp = box_samples(system, args.points, seed=7)
        stable = oracle.label(Xp, safe_region=K).labels == 1
        pr, pwall, pcpu = timed(lambda: certify_flow(system, K, settings, slices=None, points=Xp[stable]))
        proven = pr.contains(Xp[stable])
        doc["point_box"] = {"samples": args.points, "stable": int(stable.sum()), "proven": int(proven.sum()),
                            "share_of_true_pct": 100.0 * float(proven.mean()) if stable.any() else 0.0,
                            "K_share_of_true_pct": 100.0 * float(K.contains(Xp[stable]).mean()),
                            "cpu_s": pcpu, "wall_s": pwall, "boxes_integrated": pr.evidence["stats"]["integrated"]}
        if args.soundness:
            doc["point_box"]["soundness"] = soundness(system, pr, K, args.soundness)
    if args.soundness:
        doc["soundness"] = soundness(system, region, K, args.soundness)
    print(json.dumps({k: v for k, v in doc.items() if k not in ("settings", "stats", "history")}, indent=1))
    out = Path(args.out or f"/tmp/flow_{system.name}{args.tag}.json")
    out.write_text(json.dumps(doc, indent=1))
    region.save(out.with_suffix(".npz"))
    if args.md:
        pb = doc.get("point_box")
        pbs = f"{pb['share_of_true_pct']:.1f} ({pb['K_share_of_true_pct']:.1f})" if pb else "-"
        snd = doc.get("soundness")
        with open("benchmarks/results/flow.md", "a") as f:
            sl = (f"{doc['mean_coverage_pct']:.1f} (min {doc['min_coverage_pct']:.1f}) | "
                  f"{doc['mean_K_coverage_pct']:.1f}" if rows else "- | -")
            f.write(f"| {system.name} | {args.K} | {args.slices} | {' '.join(args.set) or 'defaults'} | {sl} | "
                    f"{doc['n_false_total']} | {cb.coverage_pct:.1f} "
                    f"({cbk.coverage_pct:.1f}) | {pbs} | {st['integrated']} | {doc['boxes_per_cpu_s']:.0f} | "
                    f"{cpu:.0f} | {wall:.0f} | {snd['unstable'] if snd else '-'}/{snd['samples'] if snd else '-'} |\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
