"""Flow integrator speed: CPU microseconds per box-step and box-steps per CPU second, per case and variant.

    nice python benchmarks/flow_speed.py --boxes 1000 --md

For each case, `--boxes` boxes of half-width 0.002 around uniform points of `[-0.3, 0.3]^n` are integrated for
`--t-max` simulated seconds (no target, so every box runs to the horizon: the same work for every variant), with
the tape backend (`numpy` replay / compiled `c`) and the step degree (1: first-order doubleton, 2: second order)
varied.  Also printed: interval instructions per tape.  CPU = process time of `integrate` in one process (one
thread; the machine is shared, so ratios measured in one run are what to compare).  To compare with the
integrator before the compiled tapes, run the same script from that commit's tree
(`git archive 03e043b | tar -x -C /tmp/flow_base`, `PYTHONPATH=/tmp/flow_base`, `--variants numpy:1`).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from datetime import date

import numpy as np

import certroa
from certroa.certificates.flow import FlowSettings, TargetSet, TaylorStep, TaylorTapes, integrate


def make(system, backend: str, degree: int, order: int):
    try:
        from certroa.certificates.flow import make_step
    except ImportError:  # the tree before the compiled tapes: numpy replay, first order only
        return TaylorStep(TaylorTapes(system, order))
    return make_step(system, FlowSettings(order=order, degree=degree, backend=backend))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default="case1,case2,case3")
    ap.add_argument("--boxes", type=int, default=1000)
    ap.add_argument("--t-max", type=float, default=3.0)
    ap.add_argument("--order", type=int, default=4)
    ap.add_argument("--variants", default="numpy:1,c:1,c:2", help="backend:degree, comma separated")
    ap.add_argument("--md", action="store_true")
    args = ap.parse_args()
    rows = []
    for name in args.cases.split(","):
        system = certroa.load_case(name)
        c = np.random.default_rng(0).uniform(-0.3, 0.3, (args.boxes, system.n))
        for var in args.variants.split(","):
            backend, degree = var.split(":")
            step = make(system, backend, int(degree), args.order)
            fields = FlowSettings.__dataclass_fields__
            kw = dict(order=args.order, t_max=args.t_max, width_limit=10.0, domain=10.0)
            if "degree" in fields:
                kw.update(degree=int(degree), backend=backend)
            s = FlowSettings(**kw)
            t0 = time.process_time()
            out = integrate(step, TargetSet([]), c - 0.002, c + 0.002, s)
            cpu = time.process_time() - t0
            bs = int(out.steps.sum())
            instr = getattr(step.tapes, "instructions", None)
            row = {"case": name, "n": system.n, "backend": backend, "degree": int(degree), "boxes": args.boxes,
                   "box_steps": bs, "cpu_s": cpu, "us_per_box_step": 1e6 * cpu / bs, "box_steps_per_cpu_s": bs / cpu,
                   "instructions": instr}
            rows.append(row)
            print(json.dumps(row))
    if args.md:
        with open("benchmarks/results/flow_speed.md", "a") as f:
            f.write(f"\n<!-- {date.today()} {platform.node()}, order {args.order}, {args.boxes} boxes, "
                    f"t_max {args.t_max} -->\n")
            for r in rows:
                f.write(f"| {r['case']} | {r['n']} | {r['backend']} | {r['degree']} | {r['box_steps']} | "
                        f"{r['cpu_s']:.2f} | {r['us_per_box_step']:.1f} | {r['box_steps_per_cpu_s']:.0f} |\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
