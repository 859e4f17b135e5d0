"""`certroa truth CASE`: ground-truth oracle labels of a 2-D slice grid (`--slice`) or box samples (`--box`).

    certroa truth case2 --slice x1,x3 --grid 201 --out map.npz [--png [map.png]]
    certroa truth case3 --box 100000 --out box.npz --n-jobs 2

Slice npz: `labels` (grid, grid) int8 indexed `[i, j]` = (first coordinate = axis[i], second = axis[j]),
`axis` (grid,), `pair` (2,) 0-based, `window`, `reasons`, `t_decide` (grid, grid), `settings` (JSON of the
oracle settings) and its scalar entries (`rho_max`, `eps_s`, `t_max`, `rtol`, `atol`).
Box npz: `X` (N, n), `labels` (N,) int8, `reasons`, `t_decide`, `window`, `seed`, `settings`...
Unless `--no-safe-region`, trajectories stop early on entering the verified SEP neighbourhood
(`certroa.certificates.sep_neighbourhood`), which lies inside the eps_s ball for the paper cases.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from certroa.errors import ConfigError
from certroa.systems import load_case


def register(sub) -> None:
    from certroa.commands import add_command

    p = add_command(
        sub, "truth", "ground-truth oracle labels of a slice grid or of box samples",
        "Label states with the oracle (time-domain simulation and the paper's rule: stable iff the trajectory "
        "stays inside the rho_max ball and ends within eps_s of the SEP): a grid on a 2-D slice through the SEP "
        "(--slice) or uniform samples of the whole window box (--box). The labels are written as .npz; --png also "
        "draws the slice.",
        [("certroa truth case2 --slice x1,x3 --grid 201 --out map.npz --png", "one slice of Case II, drawn"),
         ("certroa truth case3 --box 100000 --out box.npz --n-jobs 2", "box samples on two worker processes")])
    p.add_argument("case", help="case name (`certroa cases`) or path to a TOML case file")
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--slice", help="coordinate pair, e.g. x1,x3 (other coordinates at 0)")
    what.add_argument("--box", type=int, metavar="N", help="label N uniform samples of the window hypercube")
    p.add_argument("--grid", type=int, default=201, help="points per axis of the slice grid (default 201)")
    p.add_argument("--out", required=True, help="output .npz path")
    p.add_argument("--png", nargs="?", const=True, default=None, metavar="PATH",
                   help="also draw the slice (default path: OUT with .png)")
    p.add_argument("--window", type=float, default=None,
                   help="half-width w of the window [-w, w] (default: the case's [evaluation] window)")
    p.add_argument("--seed", type=int, default=0, help="seed of the box samples (default 0)")
    p.add_argument("--n-jobs", type=int, default=1, help="local worker processes (-1: all cores)")
    p.add_argument("--chunk-size", type=int, default=8192, help="most initial states per work unit")
    p.add_argument("--dask", metavar="ADDRESS", default=None, help="run on the Dask scheduler at ADDRESS")
    p.add_argument("--t-max", type=float, default=None, help="horizon in s (default: the case's [oracle] "
                   "t_max, else the decay-rate rule)")
    p.add_argument("--no-safe-region", action="store_true", help="simulate every state to T_max or divergence")
    p.set_defaults(func=run)


def _pair(text: str, n: int) -> tuple[int, int]:
    try:
        a, b = (int(t.strip().lower().lstrip("x")) - 1 for t in text.split(","))
    except ValueError:
        raise ConfigError(f"--slice {text!r} is not of the form x1,x3") from None
    if not (0 <= a < n and 0 <= b < n and a != b):
        raise ConfigError(f"--slice {text!r} needs two different coordinates among x1..x{n}")
    return a, b


def run(args) -> int:
    from certroa.certificates import sep_neighbourhood
    from certroa.oracle import OracleSettings, SimulationOracle, truth_box, truth_slice
    from certroa.oracle.executors import dask_executor

    out, png = output_paths(args)  # checked before any simulation
    system = load_case(args.case)
    settings = OracleSettings.from_system(system, **({"t_max": args.t_max} if args.t_max else {}))
    client, executor = dask_executor(args.dask) if args.dask else (None, None)
    safe = None if args.no_safe_region else sep_neighbourhood(system)
    t0 = time.perf_counter()
    with SimulationOracle(system, settings, executor=executor, n_jobs=args.n_jobs,
                          chunk_size=args.chunk_size) as oracle:
        if args.slice:
            pair = _pair(args.slice, system.n)
            tm = truth_slice(oracle, system, pair, args.grid, args.window, safe_region=safe, progress=True)
            res, g = tm.result, args.grid
            arrays = {"labels": tm.labels, "axis": tm.axis, "pair": np.array(pair), "window": tm.window,
                      "reasons": res.reasons.reshape(g, g), "t_decide": res.t_decide.reshape(g, g)}
        else:
            X, res = truth_box(oracle, system, args.box, args.window, args.seed, safe_region=safe, progress=True)
            w = float(system.evaluation.window if args.window is None else args.window)
            arrays = {"X": X, "labels": res.labels, "reasons": res.reasons, "t_decide": res.t_decide,
                      "window": w, "seed": args.seed}
    if client is not None:
        client.close()
    elapsed = time.perf_counter() - t0
    meta = {**res.settings, "case": system.name, "safe_region": None if safe is None else safe.name,
            "queries": res.queries, "seconds": elapsed}
    scalars = {k: res.settings[k] for k in ("rho_max", "eps_s", "t_max", "rtol", "atol")}
    np.savez_compressed(out, **arrays, **scalars, settings=json.dumps(meta))
    print(f"{system.name}: {res.queries} states labelled in {elapsed:.1f} s "
          f"({res.queries / max(elapsed, 1e-9):.0f} /s), stable {res.labels.mean():.4f}, "
          f"T_max {res.settings['t_max']:.4g} s; {res.reason_counts()} -> {out}")
    if png is not None:
        _draw(tm, system, png)
        print(f"drawn -> {png}")
    return 0


def output_paths(args) -> tuple[Path, Path | None]:
    """`(npz, png or None)` as they will be written (numpy appends `.npz`), checked before any work."""
    out = Path(args.out)
    if out.is_dir():
        raise ConfigError(f"--out {args.out!r} is a directory; give a file name such as map.npz")
    if out.suffix != ".npz":
        out = out.with_name(out.name + ".npz")
    if args.png and not args.slice:
        raise ConfigError("--png draws a slice; use it with --slice")
    png = None if not args.png else (out.with_suffix(".png") if args.png is True else Path(args.png))
    for path in (out, png):
        if path is None:
            continue
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"cannot create the directory of {str(path)!r} ({exc.strerror}); give a writable "
                              "path") from None
    return out, png


def _draw(tm, system, path: Path) -> None:
    from certroa.evaluation.plots import axis_labels, plot_truth_map

    plot_truth_map(tm, path, state_labels=axis_labels(system.state_names, system.state_units),
                   title=f"{system.name}: oracle truth ({tm.labels.mean() * 100:.1f} % of the grid stable)")
