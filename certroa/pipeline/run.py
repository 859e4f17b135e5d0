"""End-to-end run: every method on a case, evaluated on the paper's metric and against the oracle's truth.

    doc = run_pipeline("case1", "runs/case1", PipelineConfig.build(load_case("case1"), seed=0, truth=True))

Writes into the run directory (docs/outputs.md): `results.json` (schema `certroa.results`), `regions/<method>.npz`
(loadable by `certroa.load_region`), `truth/*.npz` (with `truth=True`), `tables.md`, `figures/*.png`.

Stages run in this order: the oracle is built; the certificates (`lqr`, `quadratic`, `neural`, then `flow` into
their union when asked); the expansion (`proposed`, grown from the union of the verified certificates; with `flow`,
the share of its readout that the flow region proves is stated in its summary, `proven_by_flow`); Monte-Carlo
evaluation on the shared per-slice samples; the audit of `audit_methods` (fresh uniform samples of each region
labelled by the oracle, the Clopper-Pearson bound on its unstable fraction; these simulations are counted apart from
the expansion's queries); the ground truth (slice grids + box samples) and each method's coverage and false
inclusion; tables; figures.
A method that fails is recorded (`failed`, with the error) and the run goes on; one that cannot finish on this
system (a verifier over its cell budget at this dimension, `certificates.budget`) is `skipped`, with the reason.
Each method is evaluated as soon
as it finishes and results.json is rewritten then (the methods still to run marked `missing`), and on Ctrl-C;
`resume=True` continues such a run.  Every region file records the system (`Region.save(system=)`), and
results.json the system's identity and the provenance of the run.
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
from certroa.evaluation.masks import MaskCache
from certroa.executors import ExecutorHandle, open_executor
from certroa.oracle import SimulationOracle, truth_box, truth_slice
from certroa.pipeline import results
from certroa.pipeline.config import PipelineConfig
from certroa.pipeline.figures import QUERIES_FILE, draw_figures, write_queries
from certroa.pipeline.methods import METHOD_IMPLS, MethodOutput, MethodSkipped, proven_share
from certroa.pipeline.provenance import provenance
from certroa.pipeline.report import write_tables
from certroa.pipeline.timing import close, new_timings, stage
from certroa.regions import load_region, trust
from certroa.systems import load_case


def _log(msg: str, config: PipelineConfig) -> None:
    if config.run.progress:
        tqdm.write(msg, file=sys.stderr)


def _entry(system, name: str, o, config, out_dir: Path, slices, samples: int, view) -> dict:
    """The method entry of results.json for a region (Monte-Carlo evaluation on the shared seeded samples);
    `view` is the region's `CachedRegion`, whose masks the later stages reuse."""
    path = out_dir / "regions" / f"{name}.npz"
    region = o.region
    if region.kind == "verified":  # the label must hold: the record is checked for this system
        res = trust.check(region, system)
        if not res.ok:
            return results.empty_method("failed", f"the region says it is verified but {res.reason}")
    ev = evaluate_region(view, slices, samples, config.run.seed, grid=config.run.grid,
                         box_samples=config.run.box_samples)
    proof = None if region.proof is None else {"kind": region.proof.kind, "digest": region.proof.digest()}
    return {"status": region.status, "kind": region.kind, "region": str(path.relative_to(out_dir)), **ev,
            "queries": o.queries, "history": o.history, "summary": o.summary, "truth": None, "audit": None,
            "error": None, "proof": proof}


def _run_method(system, config, impl, name, context, timings, out_dir):
    """Run one method; `(output or None, error or None, skipped)`; its region saved at once (progress on disk)."""
    out, err, skipped = None, None, False
    # wall, CPU (on a shared machine wall time overstates the cost) and peak memory of the method
    with stage(timings, name, "methods"):
        try:
            out = impl(system, config, context)
            out.region.save(out_dir / "regions" / f"{name}.npz", system=system)
            context["regions"][name] = out.region
        except MethodSkipped as exc:  # the stage cannot finish on this system: nothing run, the reason recorded
            err, skipped = str(exc), True
            _log(f"  {name}: skipped: {err}", config)
        except (CertroaError, ArithmeticError, ValueError, RuntimeError) as exc:
            # keep the run going: the other methods are still worth reporting; the error is recorded
            err = f"{type(exc).__name__}: {exc}"
            if config.run.progress:
                traceback.print_exc(file=sys.stderr)
            _log(f"  {name}: failed: {err}", config)
    return out, err, skipped


def _restore(system, doc: dict, name: str, out_dir: Path) -> MethodOutput | None:
    """A finished method of the run being resumed, from its entry and region file (None when it failed or was
    skipped)."""
    e = doc["methods"][name]
    if e["status"] in ("failed", "skipped"):
        return None
    region = load_region(out_dir / e["region"])
    if region.kind == "verified":
        trust.require_verified(region, system, role=f"the region of {name}")
    settings = (doc["settings"].get("methods") or {}).get(name, {})
    # what the figures draw from a live run: the readout's posterior and the expansion's queries
    artifacts = {}
    if getattr(region, "posterior", None) is not None:
        artifacts["posterior"] = region.posterior
        qfile = out_dir / QUERIES_FILE
        artifacts["queries"] = np.load(qfile) if qfile.is_file() else None
    return MethodOutput(region=region, queries=e["queries"], history=e["history"], summary=e["summary"] or {},
                        settings=settings, artifacts=artifacts)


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


def run_pipeline(case, out, config: PipelineConfig | None = None, impls: dict | None = None, oracle=None, *,
                 resume: bool = False, command: list[str] | None = None, executor=None) -> dict:
    """Run every method of `config` on `case` (a name, a TOML path or a System); returns the results doc.

    results.json is written after every method (the methods not yet run marked `missing`, `complete` false) and
    on Ctrl-C (KeyboardInterrupt is re-raised after the finished methods are written).

    Args:
        case: case name, case-file path, or a `System`.
        out: run directory (created; a library call writes into it whatever it holds, see `pipeline.outputs`).
        config: `PipelineConfig` (default: `PipelineConfig.build(system)`); it holds every stage's settings, which
            the method adapters pass to the stages.
        impls: `{method: run_fn}` replacing the stage adapters (tests, user methods); see `certroa.pipeline.methods`.
        oracle: an Oracle to use instead of the case's `SimulationOracle`.
        resume: continue the run recorded in `out/results.json`: its finished methods (and failed ones) are kept,
            the missing ones run, then truth, tables and figures; ConfigError when it was made for another system,
            case file or settings.
        command: the command line recorded in the provenance block (default `sys.argv`).
        executor: where the oracle's chunks and the verifier's cells run: a `certroa.executors.ExecutorHandle` or
            any `concurrent.futures.Executor` (left open); None opens the one `config.run.executor` names
            (`serial`, `dask`, `dask=ADDRESS`, with `config.run.workers`) for the run and closes it after.  The
            adapters find it in `context["executor"]` (a `concurrent.futures.Executor` or None) and
            `context["workers"]`.  Answers do not depend on it.
    """
    system = load_case(case) if isinstance(case, (str, Path)) else case
    config = config or PipelineConfig.build(system)
    if isinstance(executor, ExecutorHandle):
        handle = executor
    elif executor is not None:
        handle = ExecutorHandle(executor, max(1, int(config.run.workers or 1)), type(executor).__name__)
    else:
        with open_executor(config.run.executor, config.run.workers) as handle:
            return _run_pipeline(system, out, config, impls, oracle, resume, command, handle)
    return _run_pipeline(system, out, config, impls, oracle, resume, command, handle)


def _run_pipeline(system, out, config, impls, oracle, resume, command, handle: ExecutorHandle) -> dict:
    t_start, c_start = time.perf_counter(), time.process_time()
    if config.case != system.name:
        raise ConfigError(f"the config was built for case {config.case!r}, not {system.name!r}: "
                          "PipelineConfig.build(system, ...) with the system you run")
    out_dir = Path(out)
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"the run directory {str(out)!r} is a file; give a directory")
    previous = results.read(out_dir) if resume else None
    if previous is not None:
        why = results.resume_problems(previous, system, config.settings.to_dict())
        if why:
            raise ConfigError(f"cannot resume the run in {str(out)!r}: {'; '.join(why)}; run it again with --force "
                              "(or into another directory)")
    (out_dir / "regions").mkdir(parents=True, exist_ok=True)
    impls = METHOD_IMPLS if impls is None else impls
    # where the work ran: in `timings` because it changes how long, never what (results identical to serial)
    timings = new_timings(executor={"spec": handle.spec, "workers": handle.workers})
    timings["stages"]["evaluation"] = timings["stages_cpu"]["evaluation"] = 0.0
    # every region's memberships on a point set are computed once and reused by every stage (evaluation.masks)
    cache, views = MaskCache(), {}
    if oracle is None:
        # with an executor, each oracle call is cut into at least one chunk per worker (never changes a label)
        oracle = SimulationOracle(system, config.settings.oracle, executor=handle.executor,
                                  n_jobs=config.run.n_jobs if handle.executor is None else handle.workers)
    context = {"regions": {}, "oracle": oracle, "outputs": {}, "executor": handle.executor,
               "workers": handle.workers}
    slices = slices_of(system)
    samples = int(config.run.samples or system.evaluation.samples)
    methods = {name: results.empty_method("missing", "not run yet (interrupted, or still running)")
               for name in config.run.methods}
    outputs: dict = {}
    doc = {"schema": results.SCHEMA, "case": system.name, "n": system.n, "state_names": list(system.state_names),
           "seed": int(config.run.seed), "smoke": bool(config.run.smoke),
           "settings": {"pipeline": config.to_dict(), "samples": samples,
                        "evaluation": {"window": system.evaluation.window, "slices": [s.name for s in slices]},
                        "oracle": getattr(oracle, "settings_dict", dict)(), "methods": {},
                        "case_settings": config.settings.to_dict()},
           "state_units": list(getattr(system, "state_units", [""] * system.n)),
           "paper": config.settings.paper.to_dict() if config.settings.paper.present else None,
           "methods": methods, "truth": None, "timings": timings, "system": system.identity(), "complete": False,
           "provenance": provenance(command)}
    json_path = out_dir / "results.json"
    try:
        for name in config.run.methods:
            if previous is not None and previous["methods"].get(name, {}).get("status", "missing") != "missing":
                methods[name] = previous["methods"][name]
                for key in ("methods", "methods_cpu"):
                    timings[key][name] = previous["timings"].get(key, {}).get(name)
                timings["peak_mb"]["methods"][name] = (previous["timings"].get("peak_mb") or {}).get(
                    "methods", {}).get(name)
                o = _restore(system, previous, name, out_dir)
            else:
                o, err, skipped = _run_method(system, config, impls[name], name, context, timings, out_dir)
                if o is None:
                    methods[name] = results.empty_method("skipped" if skipped else "failed", err)
            if o is not None:
                outputs[name] = o
                context["regions"][name] = o.region
                doc["settings"]["methods"][name] = o.settings
                views[name] = cache.wrap(o.region)
                with stage(timings, "evaluation", add=True):
                    if methods[name]["status"] == "missing":
                        methods[name] = _entry(system, name, o, config, out_dir, slices, samples, views[name])
            results.write(doc, json_path)
        with stage(timings, "flow_share"):
            _flow_share(methods, views, config, slices, samples)
        context["outputs"] = outputs
        write_queries(outputs, out_dir)
        _finish(system, config, doc, outputs, oracle, out_dir, slices, views)
        doc["complete"] = True
    except KeyboardInterrupt:
        results.write(doc, json_path)  # what is finished, the rest marked missing
        raise
    finally:
        # rows each region evaluated and rows the cache answered (the reuse, visible per method)
        timings["contains"] = {name: v.stats.to_dict() for name, v in views.items()}
    with stage(timings, "tables"):
        write_tables(doc, out_dir / "tables.md")
    close(timings, t_start, c_start)
    results.write(doc, json_path)
    return doc


def _flow_share(methods: dict, views: dict, config, slices, samples: int) -> None:
    """The proposed readout's statement "share of the probabilistic region proven by flow" (both methods run);
    `views` the regions' `CachedRegion`s: the readout's masks on the evaluation samples are reused."""
    if not {"proposed", "flow"} <= set(views) or methods["flow"]["status"] != "verified":
        return
    share = proven_share(views["proposed"], views["flow"], slices, samples, config.run.seed,
                         box=config.run.box_samples)
    methods["proposed"]["summary"] = {**(methods["proposed"].get("summary") or {}), "proven_by_flow": share}


def _audit(system, config, doc, outputs, oracle) -> None:
    """The audit of `audit_methods` (`certroa.evaluation.audit`): fresh uniform samples of each finished region,
    labelled by the oracle; the Clopper-Pearson bound on its unstable fraction.  A resumed entry keeps its audit."""
    if config.run.audit_samples <= 0:
        return
    for name in config.run.audit_methods:
        entry = doc["methods"].get(name) or {}
        if name not in outputs or entry.get("status") in ("failed", "missing") or entry.get("audit"):
            continue
        # early stable exit only into the foundation's SEP ellipsoid, never into the region under audit
        try:
            aud = audit_region(outputs[name].region, oracle, config.run.audit_samples, config.run.audit_confidence,
                               seed=int(config.run.seed), safe_region=sep_neighbourhood(system))
        except CertroaError as exc:  # e.g. a 6-D readout that rejection from its box cannot sample: no audit
            entry["audit"] = {"error": str(exc)}
            _log(f"  audit {name}: not made: {exc}", config)
            continue
        entry["audit"] = aud.to_dict()
        _log(f"  audit {name}: eps <= {aud.eps:.3g} ({aud.unstable} unstable of {aud.samples})", config)


def _finish(system, config, doc, outputs, oracle, out_dir, slices, views) -> None:
    """The audit, the truth (and each method's comparison with it), then the figures; `views` the regions'
    `CachedRegion`s (the audit draws fresh samples: it asks the regions themselves)."""
    timings, maps = doc["timings"], {}
    with stage(timings, "audit"):
        _audit(system, config, doc, outputs, oracle)
    if config.run.truth:
        with stage(timings, "truth"):
            # early stable exit only into the foundation's SEP ellipsoid: never into a region under test, so a
            # wrong certificate cannot bias the truth it is judged against
            maps, box = _truth(system, slices, oracle, config, out_dir, sep_neighbourhood(system))
        doc["truth"] = {"slices": {s: m.truth_pct for s, m in maps.items()},
                        "mean_pct": mean_pct({s: m.truth_pct for s, m in maps.items()}),
                        "box_pct": None if box is None else 100.0 * float(np.mean(box[1] == 1)),
                        "grid": config.run.truth_grid, "box_samples": config.run.truth_box,
                        "files": sorted(str(p.relative_to(out_dir)) for p in (out_dir / "truth").glob("*.npz"))}
        with stage(timings, "comparison"):  # each region against the truth maps and the box labels
            for name in outputs:
                if doc["methods"][name]["status"] not in ("failed", "skipped"):
                    doc["methods"][name]["truth"] = {
                        "slices": {s: compare_slice(views[name], m).to_dict() for s, m in maps.items()},
                        "box": None if box is None else compare_box(views[name], *box).to_dict()}
    if config.run.figures:
        with stage(timings, "figures"):
            draw_figures(system, doc, outputs, maps, oracle, out_dir / "figures", config, regions=views)
