"""`certroa check REGION --points FILE`: which states a saved region claims and, with the oracle, which of the
claimed states are really stable."""

from __future__ import annotations

import json
from pathlib import Path


def register(sub) -> None:
    from certroa.commands import add_command

    p = add_command(
        sub, "check", "check a saved region on states: claimed, and really stable (oracle)",
        "Say which of your states a saved region claims (inside it) and, by simulating the claimed states with "
        "the case's oracle, which of them are really stable. The exit code is 1 when a claimed state is unstable "
        "(a verified region must never do this), 0 otherwise; points come from .npy, .npz (key X) or CSV files "
        "with one state per row.",
        [("certroa check runs/case1/regions/proposed.npz --points states.csv",
          "the case is read from the run directory's results.json"),
         ("certroa check cert.npz --points X.npy --case mygrid.toml --out verdicts.csv",
          "a region saved elsewhere, per-state verdicts written as CSV")])
    p.add_argument("region", help="region file written by `certroa run` (DIR/regions/<method>.npz) or Region.save")
    p.add_argument("--points", required=True, help="states: .npy, .npz (key X), or .csv/.txt (one state per row)")
    p.add_argument("--case", default=None, help="case whose oracle simulates the claimed states (default: the case "
                   "of the run directory holding the region, if any)")
    p.add_argument("--no-oracle", action="store_true", help="only say which states the region claims")
    p.add_argument("--out", default=None, help="write per-state results as CSV (columns: state, claimed, label)")
    p.set_defaults(func=run)


def _case_of(region_path: Path) -> str | None:
    """The case recorded in `results.json` of the run directory above `regions/`, if any."""
    for d in (region_path.parent.parent, region_path.parent):
        f = d / "results.json"
        if f.exists():
            try:
                return json.loads(f.read_text()).get("case")
            except json.JSONDecodeError:
                return None
    return None


def run(args) -> int:
    import numpy as np

    from certroa.errors import ConfigError
    from certroa.evaluation import check_region, load_points
    from certroa.regions import load_region

    region = load_region(args.region)
    X = load_points(args.points, region.n)
    system = None
    if not args.no_oracle:
        case = args.case or _case_of(Path(args.region))
        if case is None:
            raise ConfigError("no case known for the oracle: pass --case CASE (or --no-oracle)")
        from certroa.systems import load_case

        system = load_case(case)
        if system.n != region.n:
            raise ConfigError(f"case {case!r} has n = {system.n}, the region n = {region.n}")
    res = check_region(region, X, system=system)
    s = res.summary()
    print(f"region {region.name!r} (kind {region.kind}, status {region.status}), {s['states']} states")
    print(f"  claimed (inside the region): {s['claimed']}")
    if res.labels is not None:
        print(f"  claimed and stable (oracle): {s['claimed_stable']}")
        print(f"  claimed but UNSTABLE:        {s['claimed_unstable']}")
        for k in np.flatnonzero(res.claimed_unstable)[:10]:
            print(f"    state {k}: {np.array2string(X[k], precision=5)}")
    if args.out:
        cols = np.column_stack([np.arange(len(X)), res.claimed.astype(int),
                                res.labels if res.labels is not None else np.full(len(X), -1)])
        header = "state,claimed,label"
        np.savetxt(args.out, np.column_stack([cols, X]), delimiter=",", fmt="%.10g",
                   header=header + "," + ",".join(f"x{i + 1}" for i in range(region.n)), comments="")
        print(f"wrote {args.out}")
    return 1 if res.labels is not None and s["claimed_unstable"] else 0
