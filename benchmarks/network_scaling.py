"""How the cost of each model-level stage grows with n: rings of N units (n = 2(N-1)) and ieee39 (n = 18).

Per case: the Kron-reduced admittance, the SEP solve (damped Newton), the whole model build (`from_dict`:
validation, admittance, SEP, CasADi graph, Jacobian tape and the Hurwitz check), the Hessian tape (built lazily),
the tape lengths (instructions of f, Df, D2f), the oracle's throughput on uniform states of the window box and
of the case's first evaluation slice (paper preset, T_max by the rule; the share labelled stable is given because
diverging states stop early), and
the interval-bound cost of f, Df (10^4 boxes) and D2f (10^3 boxes) on random boxes of width 0.05 in the window.
Wall time by `perf_counter`, CPU time by `process_time` (torch one thread); the machine is shared, so wall
times are inflated by other jobs and CPU times are the load-robust figures.

    nice -n 10 python benchmarks/network_scaling.py --rings 2,3,4,5,6,7,8,9,10 --ieee39 --oracle 300 \
        --out benchmarks/results/network_scaling.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from datetime import date

import numpy as np
import torch

from certroa.oracle import SimulationOracle
from certroa.systems.case_file import from_dict, resolve
from certroa.systems.network import admittance, find_sep, validate
from certroa.systems.network_table import parse_network
from certroa.systems.ring import ring_case

try:
    import tomllib
except ImportError:  # pragma: no cover
    import tomli as tomllib


def _timed(fn, *args):
    w, c = time.perf_counter(), time.process_time()
    out = fn(*args)
    return out, time.perf_counter() - w, time.process_time() - c


def _boxes(n: int, m: int, window: float, width: float, rng) -> tuple[np.ndarray, np.ndarray]:
    lo = rng.uniform(-window, window - width, (m, n))
    return lo, lo + width


def measure(doc: dict, n_oracle: int, n_boxes: int, seed: int) -> dict:
    name = doc.get("name", "case")
    units, lines, buses = parse_network(doc["system"], name)
    validate(units, lines, name, buses)
    Y, t_adm, _ = _timed(admittance, units, lines, buses, name)
    _, t_sep, _ = _timed(find_sep, units, Y.real, Y.imag, name)
    s, t_build, c_build = _timed(from_dict, doc, name)
    _, t_hess, _ = _timed(lambda: s._tape_hess)
    rng = np.random.default_rng(seed)
    w = s.evaluation.window
    row = {"case": s.name, "n": s.n, "N": s.meta["N"], "buses": len(buses) if buses else s.meta["N"],
           "admittance_s": t_adm, "sep_s": t_sep, "build_s": t_build, "build_cpu_s": c_build, "hess_tape_s": t_hess,
           "tape_f": len(s._tape_f.code), "tape_jac": len(s._tape_jac.code), "tape_hess": len(s._tape_hess.code)}
    if n_oracle:
        oracle = SimulationOracle(s)
        i, j = s.evaluation.slices[0]
        on_slice = np.zeros((n_oracle, s.n))
        on_slice[:, [i, j]] = rng.uniform(-w, w, (n_oracle, 2))
        for tag, X in (("oracle", rng.uniform(-w, w, (n_oracle, s.n))), ("oracle_slice", on_slice)):
            res, wall, cpu = _timed(oracle.label, X)
            row.update({f"{tag}_states": n_oracle, f"{tag}_wall_s": wall, f"{tag}_cpu_s": cpu,
                        f"{tag}_per_s_wall": n_oracle / wall, f"{tag}_per_s_cpu": n_oracle / cpu,
                        f"{tag}_stable_share": float(np.mean(res.labels))})
        row.update(t_max=oracle.settings.t_max, first_slice=s.evaluation.slice_name((i, j)))
    for what, fn, m in (("f", s.f_interval, n_boxes), ("jac", s.jacobian_interval, n_boxes),
                        ("hess", s.hessian_interval, max(1, n_boxes // 10))):
        lo, hi = _boxes(s.n, m, w, 0.05, rng)
        _, wall, cpu = _timed(fn, lo, hi)
        row[f"{what}_interval_boxes"] = m
        row[f"{what}_interval_s"] = wall
        row[f"{what}_interval_cpu_s"] = cpu
    return row


def markdown(rows: list[dict]) -> str:
    head = ("| case | n | buses | admittance | SEP | build | Hessian tape | tape f / Df / D2f | oracle traj/s, box: "
            "CPU (wall), stable share | oracle, first slice | f_interval, 1e4 boxes (CPU) | "
            "jacobian_interval, 1e4 (CPU) | "
            "hessian_interval, 1e3 (CPU) |")
    out = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        ora = [f"{r[f'{t}_per_s_cpu']:.0f} ({r[f'{t}_per_s_wall']:.0f}), {r[f'{t}_stable_share']:.2f}"
               if f"{t}_per_s_cpu" in r else "-" for t in ("oracle", "oracle_slice")]
        out.append(f"| {r['case']} | {r['n']} | {r['buses']} | {r['admittance_s'] * 1e3:.2f} ms | "
                   f"{r['sep_s'] * 1e3:.1f} ms | {r['build_s']:.2f} s | {r['hess_tape_s']:.2f} s | "
                   f"{r['tape_f']} / {r['tape_jac']} / {r['tape_hess']} | {ora[0]} | {ora[1]} | "
                   f"{r['f_interval_cpu_s']:.2f} s | {r['jac_interval_cpu_s']:.2f} s | "
                   f"{r['hess_interval_cpu_s']:.2f} s |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rings", default="2,3,4,5,6,7,8,9,10", help="numbers of units N of the rings")
    ap.add_argument("--ieee39", action="store_true", help="add the ieee39 case")
    ap.add_argument("--oracle", type=int, default=300, help="uniform window states labelled per case (0: skip)")
    ap.add_argument("--boxes", type=int, default=10_000, help="boxes for f_interval / jacobian_interval")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="JSON file of the rows")
    args = ap.parse_args()
    torch.set_num_threads(1)
    docs = [ring_case(int(N)) for N in args.rings.split(",") if N]
    if args.ieee39:
        docs.append(tomllib.loads(resolve("ieee39").read_text()))
    rows = []
    for doc in docs:
        rows.append(measure(doc, args.oracle, args.boxes, args.seed))
        print(json.dumps(rows[-1]), flush=True)
    info = {"machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
                       f"Python {platform.python_version()}, torch {torch.__version__}, niceness {os.nice(0)}",
            "date": date.today().isoformat(), "load_average": os.getloadavg()}
    print(info)
    print(markdown(rows))
    if args.out:
        with open(args.out, "w") as fh:
            json.dump({"info": info, "rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
