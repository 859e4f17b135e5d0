"""End-to-end run: every method on a case, evaluated on the paper's metric and against the oracle's truth.

    doc = run_pipeline("case1", "runs/case1", PipelineConfig.build(load_case("case1"), seed=0, truth=True))

Writes into the run directory (docs/outputs.md): `results.json` (schema `certroa.results`), `regions/<method>.npz`
(loadable by `certroa.load_region`), `truth/*.npz` (with `truth=True`), `tables.md`, `figures/*.png`.

Stages run in this order: the oracle is built; the certificates (`lqr`, `quadratic`, `neural`); the expansion
(`proposed`, grown from the union of the verified certificates); Monte-Carlo evaluation on the shared per-slice
samples; the audit of `audit_methods` (fresh uniform samples of each region labelled by the oracle, the
Clopper-Pearson bound on its unstable fraction; these simulations are counted apart from the expansion's queries);
the ground truth (slice grids + box samples) and each method's coverage and false inclusion; tables; figures.
A method that fails is recorded (`failed`, with the error) and the run goes on.
"""

from __future__ import annotations

import sys
import time
import traceback
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from certroa.certificates import sep_neighbourhood
from certroa.errors import CertroaError, ConfigError
from certroa.evaluation import TruthMap, compare_box, compare_slice, evaluate_region, mean_pct, slices_of
from certroa.evaluation.audit import audit_region
from certroa.oracle import SimulationOracle, truth_box, truth_slice
from certroa.pipeline import results
from certroa.pipeline.config import PipelineConfig
from certroa.pipeline.figures import draw_figures
from certroa.pipeline.methods import METHOD_IMPLS
from certroa.pipeline.report import write_tables
from certroa.systems import load_case


def _log(msg: str, config: PipelineConfig) -> None:
    if config.run.progress:
        tqdm.write(msg, file=sys.stderr)


def _run_methods(system, config, impls, context, timings, out_dir) -> tuple[dict, dict]:
    outputs, errors = {}, {}
    bar = tqdm(config.run.methods, desc=f"{system.name}: methods", disable=not config.run.progress, file=sys.stderr)
    for name in bar:
        bar.set_postfix_str(name)
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            out = impls[name](system, config, context)
            outputs[name] = out
            out.region.save(out_dir / "regions" / f"{name}.npz")  # at once: a long run shows progress on disk
            context["regions"][name] = out.region
        except (CertroaError, ArithmeticError, ValueError, RuntimeError) as exc:
            # keep the run going: the other methods are still worth reporting; the error is recorded
            errors[name] = ("failed", f"{type(exc).__name__}: {exc}")
            if config.run.progress:
                traceback.print_exc(file=sys.stderr)
        timings["methods"][name] = time.perf_counter() - t0
        # CPU time of this process: on a shared machine wall time overstates the cost
        timings["methods_cpu"][name] = time.process_time() - c0
        if name in errors:
            _log(f"  {name}: {errors[name][0]}: {errors[name][1]}", config)
    return outputs, errors


def _truth(system, slices, oracle, config, out_dir, safe_region):
    """Ground-truth maps of every slice and of box samples, saved under `truth/`."""
    maps, tdir = {}, out_dir / "truth"
    tdir.mkdir(parents=True, exist_ok=True)
    bar = tqdm(slices, desc=f"{system.name}: ground truth", disable=not config.run.progress, file=sys.stderr)
    for sl in bar:
        bar.set_postfix_str(sl.name)
        tm = truth_slice(oracle, system, sl.pair, grid=config.run.truth_grid, window=sl.window, safe_region=safe_region)
        maps[sl.name] = TruthMap(sl, tm.axis, tm.labels, tm.result.settings)
        np.savez_compressed(tdir / f"slice_{sl.name.replace(',', '_')}.npz", labels=tm.labels, axis=tm.axis,
                            pair=np.array(sl.pair))
    box = None
    if config.run.truth_box > 0:
        X, res = truth_box(oracle, system, config.run.truth_box, window=slices[0].window, seed=int(config.run.seed) + 1,
                           safe_region=safe_region)
        box = (X, res.labels)
        np.savez_compressed(tdir / "box.npz", X=X, labels=res.labels)
    return maps, box


def run_pipeline(case, out, config: PipelineConfig | None = None, impls: dict | None = None, oracle=None) -> dict:
    """Run every method of `config` on `case` (a name, a TOML path or a System); returns the results doc.

    Args:
        case: case name, case-file path, or a `System`.
        out: run directory (created).
        config: `PipelineConfig` (default: `PipelineConfig.build(system)`); it holds every stage's settings, which
            the method adapters pass to the stages.
        impls: `{method: run_fn}` replacing the stage adapters (tests, user methods); see `certroa.pipeline.methods`.
        oracle: an Oracle to use instead of the case's `SimulationOracle`.
    """
    t_start, c_start = time.perf_counter(), time.process_time()
    system = load_case(case) if isinstance(case, (str, Path)) else case
    config = config or PipelineConfig.build(system)
    if config.case != system.name:
        raise ConfigError(f"the config was built for case {config.case!r}, not {system.name!r}: "
                          "PipelineConfig.build(system, ...) with the system you run")
    out_dir = Path(out)
    (out_dir / "regions").mkdir(parents=True, exist_ok=True)
    impls = METHOD_IMPLS if impls is None else impls
    timings = {"stages": {}, "methods": {}, "methods_cpu": {}}
    if oracle is None:
        oracle = SimulationOracle(system, config.settings.oracle, n_jobs=config.run.n_jobs)
    context = {"regions": {}, "oracle": oracle, "outputs": {}}

    outputs, errors = _run_methods(system, config, impls, context, timings, out_dir)
    context["outputs"] = outputs

    t0 = time.perf_counter()
    slices = slices_of(system)
    samples = int(config.run.samples or system.evaluation.samples)
    methods: dict = {}
    for name in config.run.methods:
        if name in errors:
            methods[name] = results.empty_method(*errors[name])
            continue
        o = outputs[name]
        path = out_dir / "regions" / f"{name}.npz"
        ev = evaluate_region(o.region, slices, samples, config.run.seed, grid=config.run.grid,
                             box_samples=config.run.box_samples)
        methods[name] = {"status": o.region.status, "kind": o.region.kind, "region": str(path.relative_to(out_dir)),
                         **ev, "queries": o.queries, "history": o.history, "summary": o.summary, "truth": None,
                         "audit": None, "error": None}
    timings["stages"]["evaluation"] = time.perf_counter() - t0

    if config.run.audit_samples > 0:
        t0 = time.perf_counter()
        for name in config.run.audit_methods:
            if name in outputs:
                # early stable exit only into the foundation's SEP ellipsoid, never into the region under audit
                methods[name]["audit"] = audit_region(
                    outputs[name].region, oracle, config.run.audit_samples, config.run.audit_confidence,
                    seed=int(config.run.seed), safe_region=sep_neighbourhood(system)).to_dict()
                _log(f"  audit {name}: eps <= {methods[name]['audit']['eps']:.3g} "
                     f"({methods[name]['audit']['unstable']} unstable of {config.run.audit_samples})", config)
        timings["stages"]["audit"] = time.perf_counter() - t0

    truth_doc, maps, box = None, {}, None
    if config.run.truth:
        t0 = time.perf_counter()
        # early stable exit only into the foundation's SEP ellipsoid: never into a region under test, so a
        # wrong certificate cannot bias the truth it is judged against
        maps, box = _truth(system, slices, oracle, config, out_dir, sep_neighbourhood(system))
        truth_doc = {"slices": {s: m.truth_pct for s, m in maps.items()},
                     "mean_pct": mean_pct({s: m.truth_pct for s, m in maps.items()}),
                     "box_pct": None if box is None else 100.0 * float(np.mean(box[1] == 1)),
                     "grid": config.run.truth_grid, "box_samples": config.run.truth_box,
                     "files": sorted(str(p.relative_to(out_dir)) for p in (out_dir / "truth").glob("*.npz"))}
        for name, o in outputs.items():
            methods[name]["truth"] = {
                "slices": {s: compare_slice(o.region, m).to_dict() for s, m in maps.items()},
                "box": None if box is None else compare_box(o.region, *box).to_dict()}
        timings["stages"]["truth"] = time.perf_counter() - t0

    doc = {"schema": results.SCHEMA, "case": system.name, "n": system.n, "state_names": list(system.state_names),
           "seed": int(config.run.seed), "smoke": bool(config.run.smoke),
           "settings": {"pipeline": config.to_dict(), "samples": samples,
                        "evaluation": {"window": system.evaluation.window, "slices": [s.name for s in slices]},
                        "oracle": getattr(oracle, "settings_dict", dict)(),
                        "methods": {name: o.settings for name, o in outputs.items()}},
           "methods": methods, "truth": truth_doc, "timings": timings}

    if config.run.figures:
        t0 = time.perf_counter()
        draw_figures(system, doc, outputs, maps, oracle, out_dir / "figures", config)
        timings["stages"]["figures"] = time.perf_counter() - t0
    timings["total_s"] = time.perf_counter() - t_start
    timings["total_cpu_s"] = time.process_time() - c_start
    write_tables(doc, out_dir / "tables.md")
    results.write(doc, out_dir / "results.json")
    return doc
