"""`certroa run CASE --out DIR`: every method on a case, the paper's tables and figures (docs/outputs.md).

The case is loaded (every table built and checked, `certroa validate`) and `--out` checked before any stage
runs: a case file with mistakes is refused with all of them listed (exit code 2), and so is a non-empty `--out`
without `--force` (which removes the earlier run's outputs first) or `--resume` (which continues the run there).
Exit code 3 when a method failed, 130 on Ctrl-C (results.json then holds the finished methods).
"""

from __future__ import annotations

import os

from certroa.settings import METHODS


def register(sub) -> None:
    from certroa.commands import add_command

    p = add_command(
        sub, "run", "run every method on a case and write results.json, regions, tables, figures",
        "Run every method on a case: the LQR and optimised quadratic certificates, the SOS polynomial and the "
        "neural certificate (its set united with its verified quadratic warm start), each proven by the sound "
        "cell verifier, and the proposed GP expansion grown from the largest verified "
        "one with oracle queries. Every region is measured on the paper's metric (Monte-Carlo share of each "
        "2-D slice window) and on the whole window box; with --truth also against the oracle's ground truth "
        "(coverage, false inclusion). Budgets come from the case file's tables (--show-settings prints them); "
        "--smoke shrinks them all for a quick look.",
        [("certroa run case1 --truth", "Case I with the ground truth, into runs/case1 (about a minute)"),
         ("certroa run mygrid.toml --smoke --methods lqr,proposed --out runs/try",
          "a quick look at your own case: two methods, shrunk budgets"),
         ("certroa run case2 --budget 100 --show-settings", "print the settings this run would use, and stop"),
         ("certroa run ieee39 --executor dask --workers 2", "the oracle and the verifier on a local Dask cluster"),
         ("certroa run ieee39 --executor dask=tcp://10.0.0.5:8786", "on a running Dask scheduler")])
    p.add_argument("case", help="case name (`certroa cases`) or path to a TOML case file")
    p.add_argument("--out", default=None, help="run directory (default: runs/<case>)")
    p.add_argument("--seed", type=int, default=None, help="seed of every random step (default: the case's "
                   "[pipeline] seed, 0)")
    p.add_argument("--budget", type=int, default=None, help="oracle query budget of the expansion "
                   "(default: the case's [expansion] budget)")
    p.add_argument("--methods", default=None, help=f"comma-separated subset of {','.join(METHODS)} "
                   "(default: the case's [pipeline] methods, all)")
    p.add_argument("--truth", action="store_true", default=None,
                   help="label every slice grid and box samples with the oracle; report coverage and false inclusion")
    p.add_argument("--smoke", action="store_true", default=None,
                   help="shrink every budget so the run takes about a minute (also CERTROA_SMOKE=1)")
    p.add_argument("--samples", type=int, default=None, help="Monte-Carlo samples per slice (default: the "
                   "case's [evaluation] samples)")
    p.add_argument("--truth-grid", type=int, default=None, help="ground-truth grid points per axis "
                   "(default: the case's [pipeline] truth_grid)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--n-jobs", type=int, default=None, help="oracle worker processes (default: the case's "
                   "[pipeline] n_jobs; -1 all cores)")
    p.add_argument("--executor", default=None, metavar="serial|dask[=ADDRESS]",
                   help="where the oracle's simulations, the verifier's cells and the flow's boxes run: serial "
                   "(default), dask (a local Dask cluster, --workers of them) or dask=ADDRESS (a running scheduler, "
                   "e.g. "
                   "dask=tcp://10.0.0.5:8786); results are those of the serial run (pip install 'certroa[dask]')")
    p.add_argument("--workers", type=int, default=None, help="workers of the local Dask cluster of --executor "
                   "dask (default: one per core)")
    p.add_argument("--show-settings", action="store_true",
                   help="print every setting this run would use (case file, smoke preset and flags) and exit")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--force", action="store_true", help="replace the run in a non-empty --out")
    p.add_argument("--resume", action="store_true", help="continue the run in --out (same case and settings)")
    p.set_defaults(func=run)


def run(args) -> int:
    import sys

    from certroa.errors import ConfigError
    from certroa.pipeline import PipelineConfig, run_pipeline
    from certroa.pipeline.outputs import check_run_dir, clear_outputs
    from certroa.pipeline.report import format_tables
    from certroa.systems import load_case
    from certroa.threads import single_threaded

    if args.force and args.resume:
        raise ConfigError("--force replaces the run in --out and --resume continues it: pass one of them")
    system = load_case(args.case)
    smoke = args.smoke or (os.environ.get("CERTROA_SMOKE", "") not in ("", "0")) or None
    config = PipelineConfig.build(system, seed=args.seed, budget=args.budget, methods=args.methods,
                                  truth=args.truth, smoke=smoke, samples=args.samples, truth_grid=args.truth_grid,
                                  figures=False if args.no_figures else None, n_jobs=args.n_jobs,
                                  executor=args.executor, workers=args.workers,
                                  progress=False if args.quiet else None)
    out = args.out or os.path.join("runs", system.name)
    if args.show_settings:
        print(f"# settings of `certroa run {args.case}` with these flags (defaults marked)")
        print(config.settings.describe(), end="")
        return 0
    check_run_dir(out, force=args.force, resume=args.resume)
    if args.force:
        clear_outputs(out)
    command = ["certroa", *getattr(args, "argv", sys.argv[1:])]
    try:
        with single_threaded():  # small batches: one thread is fastest and leaves the other core free
            doc = run_pipeline(system, out, config, resume=args.resume, command=command)
    except KeyboardInterrupt:
        print(f"certroa: interrupted: {os.path.join(out, 'results.json')} holds the finished methods; continue with "
              f"`certroa run {args.case} --out {out} --resume` (the same flags)", file=sys.stderr)
        return 130
    print(format_tables(doc))
    wrote = ["results.json", "tables.md", "tables.csv", "tables.tex", "regions/"]
    wrote += ["figures/"] if config.run.figures else []
    print("wrote " + ", ".join(f"{out}/{w}" for w in wrote))
    failed = [m for m, e in doc["methods"].items() if e["status"] == "failed"]
    if failed:
        print(f"certroa: {len(failed)} method(s) failed: {', '.join(failed)} (see methods.<name>.error in "
              "results.json)", file=sys.stderr)
        return 3
    return 0
