"""Benchmark: the SOS baseline (exact recasting + expanding interior + the shared verifier) next to the quadratics.

For each case and degree: the verified level, the ROA size of the paper's metric (% of each 2-D slice window,
`evaluate_region(region, slices_of(system), samples=100_000, seed=0)`) and of the whole window box
(`box_samples=20_000`), SDP and verification wall / CPU seconds, the Gram-basis and unknown counts (also for
programs too large to run), and a soundness battery (oracle labels of `--battery` uniform region samples).
LQR and optimised quadratic baselines (`certify_quadratic`, `optimise_quadratic`, the case's `[certificate]`
settings) are run for the cases in `--baselines`.

    nice -n 10 python benchmarks/sos.py --cases case1 case2 case3 --degrees 2 4 6 --baselines case1 case2 \\
        --out /tmp/sos.json
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import certroa
from certroa.certificates import (
    CertificateSettings,
    certify_quadratic,
    lqr_matrix,
    optimise_quadratic,
    sep_neighbourhood,
)
from certroa.certificates.sos import SOSSettings, certify_sos
from certroa.evaluation import evaluate_region, slices_of
from certroa.oracle import SimulationOracle


def sizes(region, system) -> dict:
    e = evaluate_region(region, slices_of(system), samples=100_000, seed=0, box_samples=20_000)
    return {"mean_pct": e["mean_pct"], "box_pct": e["box_pct"], "slices": e["slices"]}


def battery(system, region, n: int, seed: int = 0) -> dict:
    """Oracle labels of n uniform samples of the region (rejection from its bounding box)."""
    rng = np.random.default_rng(seed)
    lo, hi = region.bounding_box()
    X, drawn = np.zeros((0, system.n)), 0
    while X.shape[0] < n and drawn < 10**7:
        Y = rng.uniform(lo, hi, (100_000, system.n))
        drawn += Y.shape[0]
        X = np.vstack([X, Y[region.contains(Y)]])
    X = X[:n]
    res = SimulationOracle(system).label(X, safe_region=sep_neighbourhood(system))
    return {"samples": int(X.shape[0]), "unstable": int(np.sum(np.asarray(res.labels) != 1))}


def timed(fn):
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t, time.process_time() - c


def run_case(name: str, degrees, baselines: bool, n_battery: int, max_gram: int) -> dict:
    system = certroa.load_case(name)
    cs = CertificateSettings.from_system(system)
    out = {"case": name, "n": system.n, "methods": {}}
    if baselines:
        P = lqr_matrix(system)
        q, w, c = timed(lambda: certify_quadratic(system, P, rel_tol=cs.rel_tol, settings=cs.verifier()))
        out["methods"]["lqr"] = {"level": q.c, "wall_s": w, "cpu_s": c, **sizes(q, system)}
        (Po, _), w1, c1 = timed(lambda: optimise_quadratic(system, P, rounds=cs.sdp_rounds, seed=cs.seed))
        q, w, c = timed(lambda: certify_quadratic(system, Po, rel_tol=cs.rel_tol, settings=cs.verifier()))
        out["methods"]["optimised"] = {"level": q.c, "sdp_wall_s": w1, "sdp_cpu_s": c1, "wall_s": w, "cpu_s": c,
                                       **sizes(q, system)}
    for d in degrees:
        s = replace(SOSSettings(), degree=d, max_gram=max_gram, verify_max_cells=cs.max_cells)
        r, w, c = timed(lambda s=s: certify_sos(system, settings=s))
        ev, sos = r.evidence, r.evidence["sos"]
        row = {"kind": r.kind, "status": r.status, "level": r.c, "sos_status": sos["status"], "beta": sos["beta"],
               "program": sos["sizes"], "sdp_solves": sos["sdp_solves"], "sdp_wall_s": sos["sdp_s"],
               "sdp_cpu_s": sos["sdp_cpu_s"], "verify_wall_s": ev.get("verify_s"),
               "verify_cpu_s": ev.get("verify_cpu_s"),
               "total_wall_s": w, "total_cpu_s": c, "box_attempts": ev.get("box_attempts")}
        if r.kind == "verified":
            row.update(sizes(r, system))
            if n_battery:
                row["battery"] = battery(system, r, n_battery)
        out["methods"][f"sos{d}"] = row
        print(json.dumps({name: {f"sos{d}": {k: row.get(k) for k in ("status", "level", "mean_pct", "box_pct",
                                                                       "sdp_wall_s", "verify_wall_s", "battery")}}},
                         default=float), flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["case1", "case2", "case3"])
    ap.add_argument("--degrees", nargs="+", type=int, default=[2, 4, 6])
    ap.add_argument("--baselines", nargs="*", default=["case1", "case2"], help="cases on which LQR/optimised run")
    ap.add_argument("--battery", type=int, default=2000, help="oracle samples per verified SOS region (0: none)")
    ap.add_argument("--max-gram", type=int, default=SOSSettings().max_gram)
    ap.add_argument("--out", default="sos.json")
    args = ap.parse_args()
    doc = {"machine": f"{platform.machine()}, {platform.python_version()}, 2-core shared",
           "date": time.strftime("%Y-%m-%d %H:%M"), "cases": []}
    for name in args.cases:
        doc["cases"].append(run_case(name, args.degrees, name in args.baselines, args.battery, args.max_gram))
        Path(args.out).write_text(json.dumps(doc, indent=1, default=float))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
