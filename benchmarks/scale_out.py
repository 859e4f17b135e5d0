"""Scale out (issue 19 item 5): oracle and verifier throughput against Dask workers, per-task overhead, memory
of each stage at n = 18, and how the verifier's cost grows with n.

Parts (each prints one JSON block and adds it to --out):

* `growth`: per case (rings of N units, n = 2(N-1), and ieee39, n = 18): the verifier's first grid
  `initial_split^n` and the budget rule's verdict (`certificates.budget`), and the CPU cost per cell of
  `classify_cells` (LQR candidate `x^T P x` with P from `A^T P + P A = -I`, the SEP ellipsoid excluded, boxes of
  width `--cell-width` centred on uniform points of `{V <= c}` with c four times the exclusion's level, so that
  the Lie bounds do real work), and the oracle's CPU cost per trajectory on uniform states of the window box.
* `workers`: on one case (default ieee39): the same oracle batch and the same verifier batch serially, and on a
  Dask `LocalCluster` of 1 and 2 single-threaded *process* workers; the per-task overhead measured directly (a
  no-op task, and a task that only receives the oracle / the verifier job), and labels / codes checked equal to
  the serial ones.  Throughput ratio = serial wall / cluster wall (same batch, same machine, one run).
* `memory`: peak resident memory of each stage at n = 18, each in a fresh subprocess (`ru_maxrss`), minus the
  peak of a subprocess that only loads the case: oracle labelling, one verifier batch, the SDP proposal, and
  the expansion (smoke budgets, `--expansion-budget` queries).

    nice -n 10 timeout 900 python benchmarks/scale_out.py --parts growth,workers,memory \
        --out benchmarks/results/scale_out.json

The machine is shared: wall times are inflated by other jobs; CPU times are the load-robust figures.  Worker
ratios on a loaded 2-core machine are lower bounds of what a quiet or larger machine gives.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import platform
import resource
import subprocess
import sys
import time
from datetime import date

import numpy as np

import certroa
from certroa.active.initial_data import ellipsoid_samples
from certroa.certificates import lqr_matrix, sep_neighbourhood
from certroa.certificates.budget import first_grid_cells, unaffordable
from certroa.certificates.cell_pool import cell_job
from certroa.certificates.quadratic import QuadraticCandidate
from certroa.certificates.quadratic.certify import level_inside
from certroa.certificates.verifier import classify_cells
from certroa.executors import open_executor, sharing
from certroa.oracle import SimulationOracle
from certroa.settings import VerifierSettings
from certroa.systems import ring_network


def _case(name: str):
    return ring_network(int(name[4:])) if name.startswith("ring") else certroa.load_case(name)


def _cells(system, m: int, width: float, seed: int):
    """`(candidate, exclusion, level, lo, hi)`: m boxes of the given width centred in `{V <= c}`."""
    P = lqr_matrix(system, "lyap")
    cand, ex = QuadraticCandidate(P), sep_neighbourhood(system)
    c = 4 * level_inside(cand.P, ex)  # four times the largest level of V inside the exclusion
    z = ellipsoid_samples(cand.P, c, m, np.random.default_rng(seed))
    return cand, ex, c, z - width / 2, z + width / 2


def _timed(fn, *a, **kw):
    w, c = time.perf_counter(), time.process_time()
    out = fn(*a, **kw)
    return out, time.perf_counter() - w, time.process_time() - c


def growth(cases, cells: int, width: float, n_oracle: int, seed: int) -> list[dict]:
    rows = []
    for name in cases:
        s = _case(name)
        vs = VerifierSettings()
        cand, ex, c, lo, hi = _cells(s, cells, width, seed)
        classify_cells(s, cand, c, ex, lo[:2], hi[:2], vs)  # build the tapes first (lazy, once per system)
        (code, _), w, cpu = _timed(classify_cells, s, cand, c, ex, lo, hi, vs)
        X = np.random.default_rng(seed).uniform(-s.evaluation.window, s.evaluation.window, (n_oracle, s.n))
        res, ow, ocpu = _timed(SimulationOracle(s).label, X)
        rows.append({"case": name, "n": s.n, "first_grid_cells": first_grid_cells(s.n, vs),
                     "verifier_runs": unaffordable(s.n, vs) is None, "cells": cells,
                     "verifier_cpu_ms_per_cell": 1e3 * cpu / cells, "verifier_wall_ms_per_cell": 1e3 * w / cells,
                     "proven_share": float(np.mean(code >= 3)), "oracle_states": n_oracle,
                     "oracle_cpu_ms_per_traj": 1e3 * ocpu / n_oracle, "oracle_wall_ms_per_traj": 1e3 * ow / n_oracle,
                     "stable_share": float(res.labels.mean())})
        print(json.dumps(rows[-1]), flush=True)
    return rows


def _noop(*args):
    return 0


def _flow_boxes(s, m: int, seed: int, depth: int = 2):
    """`(step, targets, settings, lo, hi)`: m slice cells of the case's first evaluation slice at `depth`
    halvings of the flow's first grid (the size the flow certifier integrates in its later rounds), K the SEP
    ellipsoid; the step's tapes are built here (once)."""
    from certroa.certificates.flow import FlowSettings, make_step
    from certroa.certificates.flow import cells as cl
    from certroa.certificates.flow.targets import TargetSet, targets_of

    st = FlowSettings.from_system(s).resolve(s)
    step = make_step(s, st)
    targets = TargetSet(targets_of(sep_neighbourhood(s), s))
    c = cl.slice_cells(s.n, tuple(s.evaluation.slices[0]), st.window, st.grid * 2 ** depth, st.off_plane)
    pick = np.sort(np.random.default_rng(seed).choice(c.m, size=min(m, c.m), replace=False))
    return step, targets, st, c.lo[pick], c.hi[pick]


def _measured(fn, *args):
    """Run in the worker: `fn(*args)` and its own wall and CPU seconds (what the task costs without Dask)."""
    w, c = time.perf_counter(), time.process_time()
    out = fn(*args)
    return out, time.perf_counter() - w, time.process_time() - c


def _one_task(ex_, fn, *args):
    """`(client wall, worker wall, worker cpu)` of one task submitted alone and waited for (`pure=False`: Dask
    would otherwise hand back the result of an earlier identical task)."""
    t = time.perf_counter()
    _, w, c = ex_.submit(_measured, fn, *args, pure=False).result()
    return time.perf_counter() - t, w, c


def overhead(case: str, oracle_sizes, flow_sizes, seed: int, repeats: int = 3) -> dict:
    """Per-task overhead of a Dask worker process for the oracle's chunks and the flow certifier's pieces.

    Overhead of a task = wall seen by the client (submit to result) minus the wall the task's own work took
    inside the worker, each task submitted alone (no queueing); the first task of a worker also unpickles the
    shared input (`cold`), later ones find it cached (`warm`, the median of `repeats`).  The batch size at which
    the overhead is 10 % of the work is `overhead / (0.1 * work per item)`.
    """
    from certroa.certificates.cell_pool import _integrate_piece, _pickled
    from certroa.oracle.base import _run_shared_chunk

    s = _case(case)
    X = np.random.default_rng(seed).uniform(-s.evaluation.window, s.evaluation.window, (max(oracle_sizes), s.n))
    oracle = SimulationOracle(s)
    step, targets, st, lo, hi = _flow_boxes(s, max(flow_sizes), seed)
    out = {"case": case, "n": s.n, "oracle": [], "flow": []}
    with open_executor("dask", workers=1) as h, sharing(h.executor) as share:
        ex_ = h.executor
        out["noop_task_ms"] = 1e3 * float(np.median([_one_task(ex_, _noop)[0] for _ in range(10)]))
        oref = share((oracle, None))
        blob = _pickled(step)
        sref, tref = share.pickled(*blob), share(targets)
        out["oracle_shared_bytes"] = len(pickle.dumps((oracle, None)))
        out["step_shared_bytes"] = len(blob[1])
        for kind, sizes, call in (
                ("oracle", oracle_sizes, lambda b: (_run_shared_chunk, *oref, X[:b], 0, 0)),
                ("flow", flow_sizes, lambda b: (_integrate_piece, *sref, *tref, lo[:b], hi[:b], st))):
            for k, b in enumerate(sizes):
                runs = [_one_task(ex_, *call(b)) for _ in range(repeats + (k == 0))]
                cold = runs[0] if k == 0 else None
                warm = runs[1:] if k == 0 else runs
                ovh = float(np.median([t - w for t, w, _ in warm]))
                work = float(np.median([w for _, w, _ in warm]))
                cpu = float(np.median([c for _, _, c in warm]))
                row = {"items": b, "overhead_ms": 1e3 * ovh, "work_s": work, "work_cpu_s": cpu,
                       "overhead_pct": 100 * ovh / work, "items_for_10pct": ovh / (0.1 * work / b)}
                if cold is not None:
                    row["cold_overhead_s"] = cold[0] - cold[1]
                out[kind].append(row)
                print(json.dumps({kind: row}), flush=True)
    return out


def workers(case: str, n_oracle: int, cells: int, piece: int, width: float, seed: int, sizes=(1, 2),
            n_flow: int = 64, flow_depth: int | None = None) -> dict:
    """Oracle, flow and verifier batches serially and on LocalClusters of `sizes` process workers, through the
    production paths (`SimulationOracle(executor=)`, `cell_pool.integrate_on`, `cell_pool.classify_on`), after a
    warm-up on each cluster (every worker unpickles its shared inputs and loads its tapes once).  Speedup =
    serial wall / cluster wall; answers compared with the serial ones."""
    from certroa.certificates.cell_pool import classify_on, integrate_on
    from certroa.certificates.flow import FlowSettings
    from certroa.certificates.flow.integrate import integrate

    s = _case(case)
    X = np.random.default_rng(seed).uniform(-s.evaluation.window, s.evaluation.window, (n_oracle, s.n))
    vs = VerifierSettings()
    cand, ex, c, lo, hi = _cells(s, cells, width, seed)
    oracle = SimulationOracle(s)
    oracle.label(X[:2])  # warm up (tapes) as the workers do on their first chunk
    ref, o_w, o_c = _timed(oracle.label, X)
    classify_cells(s, cand, c, ex, lo[:2], hi[:2], vs)
    (code_ref, _), v_w, v_c = _timed(classify_cells, s, cand, c, ex, lo, hi, vs)
    # the shallowest halving of the first grid whose slice cells number at least n_flow (depth 2 has only
    # (4 * 4)^2 = 256 cells at n >= 10, so a larger --flow asked for more boxes than it got)
    depth = 2 if flow_depth is None else flow_depth
    while (FlowSettings.from_system(s).resolve(s).grid * 2 ** depth) ** 2 < n_flow:
        depth += 1
    step, targets, st, flo, fhi = _flow_boxes(s, n_flow, seed, depth)
    fref, f_w, f_c = _timed(integrate, step, targets, flo, fhi, st)
    job = cell_job(s, cand, ex, vs, None)
    out = {"case": case, "n": s.n, "oracle_states": n_oracle, "cells": cells, "piece_cells": piece,
           "flow_boxes": int(flo.shape[0]), "flow_depth": depth,
           "serial": {"oracle_wall_s": o_w, "oracle_cpu_s": o_c, "verifier_wall_s": v_w, "verifier_cpu_s": v_c,
                      "flow_wall_s": f_w, "flow_cpu_s": f_c},
           "job_bytes": len(job[1]), "clusters": {}}
    for k in sizes:
        t0 = time.perf_counter()
        with open_executor("dask", workers=k) as h:
            start = time.perf_counter() - t0
            ex_ = h.executor
            # warm-up: every worker unpickles the shared inputs and builds / loads its tapes once
            SimulationOracle(s, executor=ex_, n_jobs=k).label(X[: 2 * k])
            classify_on(ex_, job, c, lo[: 2 * k], hi[: 2 * k], piece=2)
            integrate_on(ex_, step, targets, flo[: 2 * k], fhi[: 2 * k], st, min_piece=1)
            # each stage twice: the first call may still find a worker cold (the scheduler need not have sent a
            # warm-up piece to every worker); the second is the steady state of a run, whose workers stay warm
            first = {}
            for rep in range(2):
                res, w, _ = _timed(SimulationOracle(s, executor=ex_, n_jobs=k).label, X)
                (codes, _), vw, _ = _timed(classify_on, ex_, job, c, lo, hi, piece)
                parts, fw, _ = _timed(integrate_on, ex_, step, targets, flo, fhi, st)
                if rep == 0:
                    first = {"oracle_wall_first_s": w, "verifier_wall_first_s": vw, "flow_wall_first_s": fw}
            freason = np.concatenate([p.reason for p in parts])
            fhull = np.concatenate([p.hull_hi for p in parts])
            out["clusters"][k] = {
                "start_s": start, "oracle_wall_s": w, "oracle_speedup": o_w / w,
                "labels_equal": bool(np.array_equal(res.labels, ref.labels)),
                "verifier_wall_s": vw, "verifier_speedup": v_w / vw,
                "codes_equal": bool(np.array_equal(codes, code_ref)),
                "flow_wall_s": fw, "flow_speedup": f_w / fw, "flow_tasks": len(parts),
                "flow_equal": bool(np.array_equal(freason, fref.reason) and np.array_equal(fhull, fref.hull_hi)),
                **first}
        print(json.dumps({k: out["clusters"][k]}), flush=True)
    return out


_STAGE = r"""
import json, resource, sys, numpy as np, certroa
case, stage, arg = sys.argv[1], sys.argv[2], int(sys.argv[3])
s = certroa.load_case(case)
s._tape_f, s._tape_jac
if stage == "oracle":
    from certroa.oracle import SimulationOracle
    X = np.random.default_rng(0).uniform(-s.evaluation.window, s.evaluation.window, (arg, s.n))
    SimulationOracle(s).label(X, n_traj=150)
elif stage == "verifier":
    sys.path.insert(0, "benchmarks")
    from scale_out import _cells
    from certroa.certificates.verifier import classify_cells
    from certroa.settings import VerifierSettings
    cand, ex, c, lo, hi = _cells(s, arg, 0.02, 0)
    classify_cells(s, cand, c, ex, lo, hi, VerifierSettings())
elif stage == "sdp":
    from certroa.certificates import lqr_matrix, optimise_quadratic
    optimise_quadratic(s, lqr_matrix(s, "lyap"), seed=0, rounds=arg)
elif stage == "expansion":
    from certroa.active import expand
    from certroa.certificates import sep_neighbourhood
    from certroa.oracle import SimulationOracle
    from certroa.pipeline import PipelineConfig
    st = PipelineConfig.build(s, smoke=True, budget=arg).settings.expansion
    expand(s, sep_neighbourhood(s), SimulationOracle(s), st)
print(json.dumps({"maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def memory(case: str, stages: dict[str, int]) -> dict:
    def run(stage, arg):
        t = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", _STAGE, case, stage, str(arg)], capture_output=True, text=True,
                           env={**os.environ, "PYTHONPATH": os.getcwd()}, check=True)
        return json.loads(p.stdout.strip().splitlines()[-1])["maxrss_mb"], time.perf_counter() - t

    base, _ = run("load", 0)
    out = {"case": case, "load_mb": base, "stages": {}}
    for stage, arg in stages.items():
        mb, w = run(stage, arg)
        out["stages"][stage] = {"arg": arg, "peak_mb": mb, "above_load_mb": mb - base, "wall_s": w}
        print(json.dumps({stage: out["stages"][stage]}), flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--parts", default="growth,workers,memory")
    ap.add_argument("--cases", default="ring2,ring3,ring4,ring5,ieee39", help="growth: rings ringN and case names")
    ap.add_argument("--case", default="ieee39", help="workers and memory: the case")
    ap.add_argument("--cells", type=int, default=400, help="cells per verifier measurement")
    ap.add_argument("--piece", type=int, default=100, help="workers: cells per verifier task")
    ap.add_argument("--oracle", type=int, default=400, help="states per oracle measurement")
    ap.add_argument("--cell-width", type=float, default=0.02)
    ap.add_argument("--expansion-budget", type=int, default=30)
    ap.add_argument("--memory-stages", default="oracle,verifier,sdp,expansion")
    ap.add_argument("--workers", default="1,2", help="workers: cluster sizes")
    ap.add_argument("--flow", type=int, default=64, help="workers: flow boxes per measurement")
    ap.add_argument("--flow-depth", type=int, default=None,
                    help="workers: halvings of the flow first grid (default 2, or the first holding --flow boxes)")
    ap.add_argument("--oracle-sizes", default="50,200,800", help="overhead: states per oracle task")
    ap.add_argument("--flow-sizes", default="1,4,16", help="overhead: boxes per flow task")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    import torch

    torch.set_num_threads(1)
    doc = {"machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
           "date": str(date.today()), "load_average": os.getloadavg(), "args": vars(a)}
    parts = a.parts.split(",")
    if "growth" in parts:
        doc["growth"] = growth(a.cases.split(","), a.cells, a.cell_width, a.oracle, a.seed)
    if "workers" in parts:
        doc["workers"] = workers(a.case, a.oracle, a.cells, a.piece, a.cell_width, a.seed,
                                 [int(k) for k in a.workers.split(",")], a.flow, a.flow_depth)
    if "overhead" in parts:
        doc["overhead"] = overhead(a.case, [int(k) for k in a.oracle_sizes.split(",")],
                                   [int(k) for k in a.flow_sizes.split(",")], a.seed)
    if "memory" in parts:
        args = {"oracle": a.oracle, "verifier": a.cells, "sdp": 2, "expansion": a.expansion_budget}
        doc["memory"] = memory(a.case, {k: args[k] for k in a.memory_stages.split(",")})
    doc["load_average_end"] = os.getloadavg()
    doc["cpu_s"] = resource.getrusage(resource.RUSAGE_SELF).ru_utime
    if a.out:
        with open(a.out, "w") as fh:
            json.dump(doc, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
