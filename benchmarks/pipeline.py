"""Benchmark of `certroa run`: wall time per stage and per case, oracle queries, ROA size versus queries.

    python benchmarks/pipeline.py --cases case1 case2 case3 [--truth] [--smoke] [--out runs/bench]
        [--md benchmarks/results/pipeline.md]
    python benchmarks/pipeline.py --replay RUN_DIR --out DIR [--truth] [--set samples=20000 ...]

`--probe DIR` measures the `proposed` readout of DIR alone: CPU and peak memory per rows per `contains` call, and
the trajectory ray search of the comparison figure.
`--replay` measures the stages after the certificates (evaluation, flow share, audit, truth, comparison, figures)
on the regions of a finished run: the real `run_pipeline` with each method replaced by loading its region (and
its queries, history, summary) from RUN_DIR, so the certificates are not run again.  `--set KEY=VALUE` overrides
a run setting (samples, grid, box_samples, truth_grid, truth_box, audit_samples, figure_grid) for a smaller probe.

Runs the full pipeline (`certroa.pipeline.run_pipeline`, default settings unless `--smoke`) once per case and
writes a markdown report: per-method wall time, the evaluation / truth / figure stages, the expansion's queries
and its per-round ROA size (the coverage-versus-queries curve as a table), and the final ROA sizes.
"""

from __future__ import annotations

import argparse
import platform
import time
from datetime import date
from pathlib import Path


def _row(doc: dict) -> list[str]:
    t = doc["timings"]
    lines = [f"### {doc['case']} (n = {doc['n']}){' — smoke' if doc['smoke'] else ''}", "",
             "| stage | wall (s) | CPU (s) | status | queries | mean ROA size (%) | coverage of truth (%) | "
             "worst false incl. (%) |", "|---|---|---|---|---|---|---|---|"]
    cpu = t.get("methods_cpu", {})
    for m, e in doc["methods"].items():
        cov = fi = "—"
        if e.get("truth"):
            c = [v["coverage_pct"] for v in e["truth"]["slices"].values() if v["coverage_pct"] is not None]
            cov = f"{sum(c) / len(c):.2f}" if c else "—"
            fi = f"{max(v['false_inclusion_pct'] for v in e['truth']['slices'].values()):.3f}"
        mp = "—" if e["mean_pct"] is None else f"{e['mean_pct']:.2f}"
        c = f"{cpu[m]:.1f}" if m in cpu else "—"
        lines.append(f"| {m} | {t['methods'].get(m, 0):.1f} | {c} | {e['status']} | {e['queries'] or '—'} | {mp} | "
                     f"{cov} | {fi} |")
    for s, v in t["stages"].items():
        lines.append(f"| ({s}) | {v:.1f} | | | | | | |")
    if doc.get("truth"):
        lines.append(f"| (ground truth, {doc['truth']['grid']}² per slice) | | | | | {doc['truth']['mean_pct']:.2f} "
                     "| 100 | 0 |")
    tc = t.get("total_cpu_s")
    lines.append(f"| **total** | **{t['total_s']:.1f}** | {'—' if tc is None else f'{tc:.1f}'} | | | | | |")
    hist = [h for h in ((doc["methods"].get("proposed") or {}).get("history") or []) if h["mean_pct"] is not None]
    if hist:
        lines += ["", "ROA size of the expansion after each round (readout raster of the history, mean over slices):",
                  "", "| queries | " + " | ".join(str(h["queries"]) for h in hist) + " |",
                  "|---|" + "---|" * len(hist),
                  "| ROA size (%) | " + " | ".join(f"{h['mean_pct']:.1f}" for h in hist) + " |"]
    return lines + [""]


def replay_impls(run_dir) -> dict:
    """`{method: adapter}` that hands back the region a finished run saved for it (no certificate is run again)."""
    import numpy as np

    from certroa.pipeline import MethodOutput, results
    from certroa.pipeline.figures import QUERIES_FILE
    from certroa.regions import load_region

    run_dir = Path(run_dir)
    doc = results.read(run_dir)

    def make(name):
        def impl(system, config, context):
            e = doc["methods"][name]
            if not e.get("region"):
                raise RuntimeError(f"the replayed run has no region for {name} ({e['status']})")
            region = load_region(run_dir / e["region"])
            art = {}
            if getattr(region, "posterior", None) is not None:
                q = run_dir / QUERIES_FILE
                art = {"posterior": region.posterior, "queries": np.load(q) if q.is_file() else None}
            return MethodOutput(region, queries=e["queries"], history=e["history"], summary=e["summary"] or {},
                                settings=(doc["settings"].get("methods") or {}).get(name, {}), artifacts=art)
        return impl

    return {name: make(name) for name in doc["methods"]}, doc


def probe(run_dir, states: int, batches: list[int]) -> None:
    """CPU s and peak resident MB of the run's `proposed` readout on `states` uniform slice states per rows-per-call
    in `batches` (VmHWM reset before each), then the 48-ray trajectory search of the comparison figure."""
    import numpy as np

    from certroa.evaluation import slices_of
    from certroa.evaluation.plots import boundary_points
    from certroa.pipeline.timing import _hwm_mb, reset_peak
    from certroa.regions import load_region
    from certroa.systems import load_case

    doc_case = __import__("certroa.pipeline", fromlist=["results"]).results.read(run_dir)["case"]
    r = load_region(Path(run_dir) / "regions" / "proposed.npz")
    sl = slices_of(load_case(doc_case))[0]
    X = sl.uniform(states, 1)
    ref = None
    for b in batches:
        reset_peak()
        c0 = time.process_time()
        out = np.concatenate([r.contains(X[s:s + b]) for s in range(0, states, b)])
        c = time.process_time() - c0
        same = ref is None or bool(np.array_equal(ref, out))
        ref = out if ref is None else ref
        print(f"{b} rows per call: {c:.1f} s CPU ({1e3 * c / states:.2f} ms per state), peak {_hwm_mb():.0f} MB, "
              f"same masks: {same}", flush=True)
    a = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    c0 = time.process_time()
    boundary_points(r, sl, np.column_stack([np.cos(a), np.sin(a)]))
    print(f"48 trajectory rays at once: {time.process_time() - c0:.1f} s CPU")


def _value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def main(argv=None) -> int:
    import torch

    from certroa.pipeline import PipelineConfig, run_pipeline
    from certroa.systems import load_case

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", nargs="+", default=["case1", "case2", "case3"])
    p.add_argument("--truth", action="store_true")
    p.add_argument("--smoke", action="store_true")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="runs/bench")
    p.add_argument("--md", default="benchmarks/results/pipeline.md")
    p.add_argument("--note", default="Wall times are upper bounds when other jobs share the two cores; the CPU "
                   "column is this process's CPU time.", help="a sentence on the machine's load during the runs")
    p.add_argument("--from-runs", nargs="+", default=None, metavar="DIR",
                   help="do not run: write the report from finished run directories (`certroa run ... --out DIR`)")
    p.add_argument("--replay", default=None, metavar="DIR",
                   help="run the stages after the certificates on the regions of the finished run in DIR")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="run settings for --replay")
    p.add_argument("--probe", default=None, metavar="DIR", help="cost and peak memory of DIR's readout per rows per "
                   "call (--probe-states, --probe-batches) and of the trajectory ray search")
    p.add_argument("--probe-states", type=int, default=8000)
    p.add_argument("--probe-batches", type=int, nargs="+", default=[8000, 2000, 500])
    args = p.parse_args(argv)
    if args.probe:
        probe(args.probe, args.probe_states, args.probe_batches)
        return 0
    if args.replay:
        impls, old = replay_impls(args.replay)
        system = load_case(old["case"])
        kw = {k: _value(v) for k, v in (item.split("=", 1) for item in args.set)}
        pipe = old["settings"]["pipeline"]
        base = {k: pipe[k] for k in ("seed", "truth", "samples", "grid", "box_samples", "truth_grid", "truth_box",
                                     "audit_samples", "figures", "figure_grid") if k in pipe}
        config = PipelineConfig.build(system, **{**base, "methods": ",".join(impls), "progress": False, **kw})
        t0, c0 = time.perf_counter(), time.process_time()
        doc = run_pipeline(system, args.out, config, impls=impls)
        print(f"replay of {args.replay}: {time.perf_counter() - t0:.1f} s wall, {time.process_time() - c0:.1f} s CPU "
              f"-> {args.out}")
        lines = _row(doc)
        print("\n".join(lines))
        return 0
    if args.from_runs:
        from certroa.pipeline import results

        docs = [results.read(d) for d in args.from_runs]
        args.cases = [d["case"] for d in docs]
        args.truth = all(d["truth"] is not None for d in docs)
    lines = ["# Pipeline benchmark (`certroa run`)", "",
             f"Machine: 2-core CPU, 24 GB, Python {platform.python_version()}, {date.today().isoformat()}; torch one "
             "thread; serial oracle.", "",
             ("Runs: `certroa run CASE --truth --out DIR` per case, then `python benchmarks/pipeline.py --from-runs "
              "DIR ...`" if args.from_runs else
              f"Command: `python benchmarks/pipeline.py --cases {' '.join(args.cases)}"
              f"{' --truth' if args.truth else ''}{' --smoke' if args.smoke else ''}`"), "",
             args.note, ""]
    for k, case in enumerate(args.cases):
        if args.from_runs:
            lines += _row(docs[k])
            continue
        t0 = time.perf_counter()
        system = load_case(case)
        config = PipelineConfig.build(system, seed=args.seed, truth=args.truth, smoke=args.smoke, progress=False)
        doc = run_pipeline(system, Path(args.out) / case, config)
        lines += _row(doc)
        print(f"{case}: {time.perf_counter() - t0:.1f} s")
    Path(args.md).parent.mkdir(parents=True, exist_ok=True)
    Path(args.md).write_text("\n".join(lines))
    print(f"wrote {args.md}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
