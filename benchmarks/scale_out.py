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
from certroa.certificates.cell_pool import _classify_piece, cell_job
from certroa.certificates.quadratic import QuadraticCandidate
from certroa.certificates.quadratic.certify import level_inside
from certroa.certificates.verifier import classify_cells
from certroa.executors import map_ordered, open_executor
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


def _receive(obj):
    return 0


def workers(case: str, n_oracle: int, cells: int, piece: int, width: float, seed: int, sizes=(1, 2)) -> dict:
    s = _case(case)
    X = np.random.default_rng(seed).uniform(-s.evaluation.window, s.evaluation.window, (n_oracle, s.n))
    vs = VerifierSettings()
    cand, ex, c, lo, hi = _cells(s, cells, width, seed)
    oracle = SimulationOracle(s)
    oracle.label(X[:2])  # warm up (tapes) as the workers do on their first chunk
    ref, o_w, o_c = _timed(oracle.label, X)
    classify_cells(s, cand, c, ex, lo[:2], hi[:2], vs)
    (code_ref, _), v_w, v_c = _timed(classify_cells, s, cand, c, ex, lo, hi, vs)
    job, job_s, _ = _timed(cell_job, s, cand, ex, vs, None)
    out = {"case": case, "n": s.n, "oracle_states": n_oracle, "cells": cells, "piece_cells": piece,
           "serial": {"oracle_wall_s": o_w, "oracle_cpu_s": o_c, "verifier_wall_s": v_w, "verifier_cpu_s": v_c},
           "job_bytes": len(job[1]), "job_pickle_s": job_s, "clusters": {}}
    for k in sizes:
        t0 = time.perf_counter()
        with open_executor("dask", workers=k) as h:
            start = time.perf_counter() - t0
            ex_ = h.executor
            # per-task overhead: a no-op, then a task that only receives the oracle / the verifier job
            map_ordered(_noop, [()] * k, ex_)
            _, noop_w, _ = _timed(map_ordered, _noop, [()] * 40, ex_)
            _, recv_w, _ = _timed(map_ordered, _receive, [(oracle,)] * 20, ex_)
            # warm-up: every worker builds its tapes once (a first chunk / first piece)
            map_ordered(_classify_piece, [(job[0], job[1], c, lo[:2], hi[:2])] * (4 * k), ex_)
            SimulationOracle(s, executor=ex_, n_jobs=4 * k).label(X[: 4 * k])
            res, w, _ = _timed(SimulationOracle(s, executor=ex_, n_jobs=k).label, X)
            items = [(job[0], job[1], c, lo[i:i + piece], hi[i:i + piece]) for i in range(0, cells, piece)]
            parts, vw, _ = _timed(map_ordered, _classify_piece, items, ex_)
            codes = np.concatenate([p[0] for p in parts])
            out["clusters"][k] = {
                "start_s": start, "noop_task_ms": 1e3 * noop_w / 40, "oracle_object_task_ms": 1e3 * recv_w / 20,
                "oracle_wall_s": w, "oracle_speedup": o_w / w, "labels_equal": bool(np.array_equal(res.labels,
                                                                                                   ref.labels)),
                "verifier_wall_s": vw, "verifier_speedup": v_w / vw, "verifier_tasks": len(items),
                "codes_equal": bool(np.array_equal(codes, code_ref))}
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
                                 [int(k) for k in a.workers.split(",")])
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
