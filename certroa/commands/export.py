"""`certroa export REGION --format json|python|casadi [--out F]`: a saved region in a form that loads without
certroa, with everything its claim depends on (docs/export.schema.json)."""

from __future__ import annotations

from pathlib import Path

from certroa.commands import add_command, case_of_region

SUFFIX = {"json": ".json", "python": ".py", "casadi": ".casadi"}


def register(sub) -> None:
    p = add_command(
        sub, "export", "write a saved region as JSON, a standalone Python module or a CasADi Function",
        "Export a region (a .npz written by `certroa run`, `certroa verify` or Region.save) so that it can be used "
        "without certroa. json writes the set's numbers and its claim (V and level, domain D, exclusion E, the "
        "system fingerprint, the proof record when the region carries one) plus certroa_evaluator.py, which needs "
        "only numpy; python writes one self-contained module; casadi a Function region(x) -> (g, inside) with "
        "g <= 0 exactly on the set. A file read back with certroa.load_export is of kind `reference`: only "
        "`certroa recheck` makes it verified again.",
        [("certroa export runs/case1/regions/neural.npz", "JSON next to the region, with certroa_evaluator.py"),
         ("certroa export runs/case2/regions/quadratic.npz --format python --out quadratic_case2.py",
          "one Python file: `import quadratic_case2; quadratic_case2.region_contains(X)`"),
         ("certroa export cert.npz --format casadi --case mygrid.toml", "a CasADi Function (cert.casadi)")])
    p.add_argument("region", help="region file (.npz) written by `certroa run` (DIR/regions/<method>.npz) or "
                   "Region.save")
    p.add_argument("--format", choices=tuple(SUFFIX), default="json", help="output format (default json)")
    p.add_argument("--out", default=None, help="file to write (default: the region's path with .json / .py / "
                   ".casadi)")
    p.add_argument("--case", default=None, help="case the region was proven for: its fingerprint goes into the "
                   "export (default: the case of the run directory holding the region, if any)")
    p.set_defaults(func=run)


def run(args) -> int:
    from certroa.export import write_export
    from certroa.regions import load_region

    region = load_region(args.region)
    case = args.case or case_of_region(args.region)
    system = None
    if case is not None:
        from certroa.systems import load_case

        system = load_case(case)
    out = Path(args.out) if args.out else Path(args.region).with_suffix(SUFFIX[args.format])
    files = write_export(region, out, args.format, system=system)
    print(f"exported {region.name!r} ({region.type_name}, kind {region.kind}, status {region.status}) -> "
          + ", ".join(str(f) for f in files))
    if system is None:
        print("  no case given: the export carries no system fingerprint (pass --case CASE)")
    return 0
