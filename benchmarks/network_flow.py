"""Flow certificates on a network case (issue 19 item 3): how much of the true ROA validated integration into the
SEP ellipsoid proves at n = 18, and what a proven box costs.

Parts (each prints JSON lines and adds a block to --out):

* `widths`: boxes of half-width `--widths` (every coordinate; the plane coordinates centred at `--points`
  uniform points of the case's first evaluation slice, seed `--seed`, the first two points at (0.05, 0.05) and
  (0.2, -0.1) near the SEP) integrated into K = `sep_neighbourhood(system)` with the case's flow settings:
  stop reasons, entry times, CPU seconds per box.  It says which box size the flow can prove at this n, hence
  how many boxes a given share of a slice would need.
* `slices`: `certify_flow` on the case's named evaluation slices (`system.evaluation.slices`, not all pairs) into
  K with `FlowSettings.from_system` (the budgets by dimension, `--grid/--max-depth/--max-boxes` override), then
  the share of the true ROA it proves on each slice (truth maps: `--truth-dir` holding `slice_xI_xJ.npz` from
  `certroa run --truth`, else the oracle on a `--truth-grid`^2 grid), false inclusions, and the share of
  `--box` uniform window-box states it contains (with their oracle labels).

    nice -n 10 timeout 1800 python benchmarks/network_flow.py --case ieee39 --parts widths,slices \
        --out benchmarks/results/network_flow.json

Wall times on the shared machine are inflated by other jobs; CPU seconds (process time) are the figures to use.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import time
from datetime import date
from pathlib import Path

import numpy as np

import certroa
from certroa.certificates import sep_neighbourhood
from certroa.certificates.flow import FlowSettings, certify_flow, make_step
from certroa.certificates.flow.integrate import REASONS, integrate
from certroa.certificates.flow.targets import TargetSet, targets_of
from certroa.evaluation.slices import slices_of
from certroa.oracle import SimulationOracle


def _cpu(fn, *a, **kw):
    w, c = time.perf_counter(), time.process_time()
    out = fn(*a, **kw)
    return out, time.process_time() - c, time.perf_counter() - w


def widths(s, K, settings, half_widths, points: int, seed: int) -> dict:
    sl = slices_of(s)[0]
    U = np.random.default_rng(seed).uniform(-sl.window, sl.window, (points, 2))
    U[:2] = [[0.05, 0.05], [0.2, -0.1]][: min(2, points)]
    C = sl.embed(U)
    step, cpu_step, _ = _cpu(make_step, s, settings)
    targets = TargetSet(targets_of(K, s))
    out = {"slice": sl.name, "points": U.tolist(), "step_cpu_s": cpu_step, "rows": []}
    for hw in half_widths:
        o, cpu, wall = _cpu(integrate, step, targets, C - hw, C + hw, settings)
        row = {"half_width": hw, "counts": o.counts(), "reasons": [REASONS[k] for k in o.reason],
               "t": np.round(o.t, 2).tolist(), "steps": o.steps.tolist(), "cpu_s_per_box": cpu / points,
               "wall_s": wall}
        out["rows"].append(row)
        print(json.dumps(row), flush=True)
    return out


def _truth(s, sl, truth_dir, grid: int):
    path = Path(truth_dir or "") / f"slice_x{sl.pair[0] + 1}_x{sl.pair[1] + 1}.npz"
    if truth_dir and path.exists():
        d = np.load(path)
        return sl.grid(d["axis"]), d["labels"].ravel().astype(bool), str(path)
    X = sl.grid(sl.axis(grid))
    return X, SimulationOracle(s).label(X).labels.astype(bool), f"oracle {grid}^2"


def slices(s, K, settings, truth_dir, truth_grid: int, box: int, seed: int) -> dict:
    region, cpu, wall = _cpu(certify_flow, s, K, settings, slices="all", progress=False)
    st = region.evidence["stats"]
    out = {"settings": region.evidence["settings"], "cpu_s": cpu, "wall_s": wall, "boxes": region.n_boxes,
           "stats": st, "slices": {}}
    print(json.dumps({k: out[k] for k in ("cpu_s", "wall_s", "boxes", "stats")}), flush=True)
    for sl in slices_of(s):
        X, lab, src = _truth(s, sl, truth_dir, truth_grid)
        inR, inK = region.contains(X), K.contains(X)
        row = {"truth_pct": 100 * lab.mean(), "K_pct": 100 * inK.mean(), "flow_pct": 100 * inR.mean(),
               "of_truth_pct": 100 * inR.sum() / max(1, lab.sum()), "false_inclusions": int(np.sum(inR & ~lab)),
               "truth": src}
        out["slices"][sl.name] = row
        print(json.dumps({sl.name: row}), flush=True)
    out["mean_of_truth_pct"] = float(np.mean([r["of_truth_pct"] for r in out["slices"].values()]))
    if box:
        w = s.evaluation.window
        Xb = np.random.default_rng(seed).uniform(-w, w, (box, s.n))
        lab = SimulationOracle(s).label(Xb).labels.astype(bool)
        inR = region.contains(Xb)
        out["box"] = {"states": box, "truth_pct": 100 * lab.mean(), "flow_pct": 100 * inR.mean(),
                      "false_inclusions": int(np.sum(inR & ~lab))}
        print(json.dumps({"box": out["box"]}), flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default="ieee39")
    ap.add_argument("--parts", default="widths,slices")
    ap.add_argument("--widths", default="0.01,0.001", help="widths: box half-widths")
    ap.add_argument("--points", type=int, default=6)
    ap.add_argument("--grid", type=int, default=None)
    ap.add_argument("--max-depth", type=int, default=None)
    ap.add_argument("--max-boxes", type=int, default=None)
    ap.add_argument("--truth-dir", default=None)
    ap.add_argument("--truth-grid", type=int, default=41)
    ap.add_argument("--box", type=int, default=0, help="slices: window-box states labelled and tested")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    s = certroa.load_case(a.case)
    K = sep_neighbourhood(s)
    over = {k: v for k, v in (("grid", a.grid), ("max_depth", a.max_depth), ("max_boxes", a.max_boxes))
            if v is not None}
    settings = FlowSettings.from_system(s).replace(**over).resolve(s)
    doc = {"machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
           "date": str(date.today()), "load_average": os.getloadavg(), "args": vars(a), "case": a.case, "n": s.n,
           "K": {"name": K.name, "c": float(K.c),
                 "axis_intercepts": [float(np.sqrt(K.c / K.P[i, i])) for i in range(s.n)]}}
    parts = a.parts.split(",")
    if "widths" in parts:
        doc["widths"] = widths(s, K, settings, [float(x) for x in a.widths.split(",")], a.points, a.seed)
    if "slices" in parts:
        doc["slices"] = slices(s, K, settings, a.truth_dir, a.truth_grid, a.box, a.seed)
    doc["load_average_end"] = os.getloadavg()
    doc["cpu_s"] = resource.getrusage(resource.RUSAGE_SELF).ru_utime
    if a.out:
        with open(a.out, "w") as fh:
            json.dump(doc, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
