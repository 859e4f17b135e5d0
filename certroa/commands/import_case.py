"""`certroa import SOURCE --gfm TABLE --out CASE.toml`: standard power-flow data -> a certroa network case file.

SOURCE is a MATPOWER `.m` file, a pandapower `.json` file or `pandapower:NAME` (a network of
`pandapower.networks`, e.g. `pandapower:case39`); TABLE gives H, X_int (and D or a uniform D/M) per generator
(`certroa/interop/gfm_table.py`).  The power flow gives E and P; the file states where every number came from.
Needs the optional extra: `pip install 'certroa[network]'`.
"""

from __future__ import annotations

import shlex
from pathlib import Path

from certroa.errors import CaseError


def register(sub) -> None:
    from certroa.commands import add_command

    p = add_command(
        sub, "import", "write a network case file from MATPOWER / pandapower data and GFM parameters",
        "Turn standard power-flow data into a certroa network case: a MATPOWER .m file, a pandapower .json file "
        "or pandapower:NAME, plus a small table of GFM parameters (bus, H, X_int and D or a uniform D/M per "
        "generator). An AC power flow gives E and P, loads become impedances at the power-flow voltage, and the "
        "file says beside every number where it came from. Needs `pip install 'certroa[network]'`.",
        [("certroa import pandapower:case39 --gfm examples/networks/ieee39_gfm.toml --out ieee39.toml",
          "the New England system with the shipped GFM table"),
         ("certroa import grid.m --gfm gfm.csv --d-over-m 0.1 --slices auto --out grid.toml",
          "a MATPOWER file, uniform damping, weak-mode slices")])
    p.add_argument("source", help="MATPOWER .m file, pandapower .json file, or pandapower:NAME")
    p.add_argument("--gfm", required=True, help="GFM parameter table (.toml or .csv): bus, H, X_int[, D] per generator")
    p.add_argument("--out", required=True, help="case file to write (.toml)")
    p.add_argument("--name", default=None, help="case name (default: the data's)")
    p.add_argument("--description", default=None)
    p.add_argument("--d-over-m", type=float, default=None, help="uniform D/M (1/s), overrides the table's")
    p.add_argument("--slices", default=None,
                   help='evaluation slices: "auto" (weak-mode rule), "all", or "x1,x2;x3,x4" (default: none written)')
    p.add_argument("--window", type=float, default=None, help="evaluation window half-width")
    p.add_argument("--samples", type=int, default=None, help="Monte-Carlo samples per slice")
    p.add_argument("--note", action="append", default=[], help="comment line above [evaluation] (repeatable)")
    p.add_argument("--force", action="store_true", help="overwrite an existing --out file")
    p.set_defaults(func=run)


def run(args) -> int:
    from certroa.interop.import_network import import_network

    out = Path(args.out)
    if out.exists() and not args.force:
        raise CaseError(f"{out} exists; pass --force to overwrite it")
    ev = {}
    if args.window is not None:
        ev["window"] = args.window
    if args.samples is not None:
        ev["samples"] = args.samples
    if args.slices is not None:
        ev["slices"] = args.slices if args.slices in ("auto", "all") else [s.strip() for s in args.slices.split(";")]
    command = _command_line(args)
    case = import_network(args.source, args.gfm, name=args.name, description=args.description,
                          d_over_m=args.d_over_m, evaluation=ev or None, evaluation_notes=args.note, command=command)
    out.write_text(case.text)
    s = case.system()
    print(f"wrote {out}: {s.name}, {len(case.doc['system']['unit'])} units, {len(case.data.bus_ids)} buses, n = {s.n}")
    print(f"power flow: {case.power_flow.iterations} Newton steps, mismatch {case.power_flow.mismatch:.1e} p.u.; "
          f"SEP Hurwitz, slowest decay {s.slowest_decay_rate:.4g} 1/s")
    if "evaluation" in case.doc:
        print(f"evaluation: {case.doc['evaluation']}")
    return 0


def _command_line(args) -> str:
    """The command that rewrites this file, rebuilt from the parsed arguments (for the file's header)."""
    parts = ["certroa", "import", args.source, "--gfm", args.gfm]
    for flag, value in (("--name", args.name), ("--description", args.description), ("--d-over-m", args.d_over_m),
                        ("--slices", args.slices), ("--window", args.window), ("--samples", args.samples)):
        if value is not None:
            parts += [flag, str(value)]
    for note in args.note:
        parts += ["--note", note]
    return " ".join(shlex.quote(p) for p in parts + ["--out", args.out])
