"""Re-run the expansion of a finished `certroa run` from its saved verified regions, with settings overrides, and
measure the readout against that run's truth maps (slices and box).

    python benchmarks/expansion_from_run.py CASE RUN_DIR TAG '{"n_core_boundary": 0}' [--box BOX.npz]
        [--save READOUT.npz] [--audit N] [--readout SAVED.npz]

Prints one JSON line: core, overrides, queries, CPU s, per-slice coverage of the truth and false inclusion (% of
the window), box coverage and false inclusion (on the run's `truth/box.npz`, or `--box`: any npz with `X`,
`labels`, e.g. a larger uniform box set), and with `--audit N` the audit of the readout (N uniform samples,
seed 987654, confidence 1 - 1e-6, the core as the oracle's safe region).  `--readout` measures a saved readout
(e.g. the run's own `regions/proposed.npz`: the baseline) by the same code instead of re-running the expansion.
`--save` keeps the readout, so
`benchmarks/expansion_readout.py` can re-read it out with other levels.  Used for the session-5 boundary-positive
comparison and the session-8 rows (benchmarks/results/expansion.md).
"""

import argparse
import dataclasses
import json
import os
import time

import numpy as np
import torch

import certroa
from certroa.active import expand
from certroa.evaluation.audit import audit_region
from certroa.oracle import SimulationOracle
from certroa.pipeline.methods.proposed import choose_core
from certroa.regions import load_region
from certroa.settings.expansion import ExpansionSettings


def slice_grid(d, n):
    """States `(101^2, n)` of a saved truth slice (`labels` indexed [i, j] = (axis[i], axis[j]))."""
    a, b = d["pair"]
    ax = d["axis"]
    G = np.stack(np.meshgrid(ax, ax, indexing="ij"), -1).reshape(-1, 2)
    X = np.zeros((len(G), n))
    X[:, [a, b]] = G
    return X, d["labels"].reshape(-1), [int(a), int(b)]


def main() -> None:
    torch.set_num_threads(1)
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("run")
    ap.add_argument("tag")
    ap.add_argument("overrides", nargs="?", default="{}")
    ap.add_argument("--box", default=None)
    ap.add_argument("--save", default=None)
    ap.add_argument("--audit", type=int, default=0)
    ap.add_argument("--readout", default=None)
    args = ap.parse_args()
    case, run, tag, over = args.case, args.run, args.tag, json.loads(args.overrides)
    system = certroa.load_case(case)
    regs = {m: load_region(f"{run}/regions/{m}.npz") for m in ("flow", "neural", "quadratic", "lqr")
            if os.path.exists(f"{run}/regions/{m}.npz")}
    name, core = choose_core(system, regs)
    st = ExpansionSettings.from_system(system)
    st = dataclasses.replace(st, **{k: tuple(v) if isinstance(v, list) else v for k, v in over.items()})
    t0 = time.process_time()
    if args.readout:
        R = load_region(args.readout)
        queries, hyper = R.evidence.get("queries"), R.evidence.get("hyperparameters", {})
    else:
        res = expand(system, core, SimulationOracle(system), st)
        R, queries, hyper = res.readout, int(res.queries), res.readout.evidence.get("hyperparameters", {})
        edge = [int(h.get("edge_queries", 0)) for h in res.history]
    out = {"tag": tag, "core": name, "over": over, "queries": queries, "cpu": time.process_time() - t0,
           "slices": []}
    if not args.readout:
        out["edge_queries"] = int(sum(edge))
    for f in sorted(os.listdir(f"{run}/truth")):
        d = np.load(f"{run}/truth/{f}")
        if "axis" not in d:
            continue
        X, lab, pair = slice_grid(d, system.n)
        inR = R.contains(X)
        out["slices"].append({"pair": pair, "coverage": float((inR & (lab == 1)).sum() / (lab == 1).sum()),
                              "false_pct": float(100 * (inR & (lab == 0)).mean())})
    d = np.load(args.box or f"{run}/truth/box.npz")
    inR = R.contains(d["X"])
    lab = d["labels"]
    out["box_samples"] = int(len(lab))
    out["box_coverage"] = float((inR & (lab == 1)).sum() / (lab == 1).sum())
    out["box_false_pct"] = float(100 * (inR & (lab == 0)).mean())
    out["box_claimed_pct"] = float(100 * inR.mean())
    out["hyper"] = {k: v for k, v in hyper.items() if k in ("outputscale", "lengthscales", "points")}
    if args.save:
        R.save(args.save)
    if args.audit:
        t1 = time.process_time()
        a = audit_region(R, SimulationOracle(system), args.audit, 1 - 1e-6, seed=987654, safe_region=core)
        out["audit"] = {"unstable": a.unstable, "samples": a.samples, "eps": a.eps, "reasons": a.reasons,
                        "cpu": time.process_time() - t1}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
