"""`certroa check REGION --points FILE`: which states a saved region claims and, with the oracle, which of the
claimed states are really stable.

The system is the one the region records (its fingerprint and case file: path, sha256 and text, written by
`certroa run` and `Region.save(system=)`), so a region of a user's own case file is checked without `--case`;
`--case` must name that same system (same fingerprint), else the check is refused (exit 2).  A region of kind
verified must also carry a proof record for it.  Exit codes: 0 no claimed state is unstable, 1 a claimed state is
unstable, 2 bad input (region, points, case).
"""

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
                   "recorded in the region file, else the case of the run directory holding it)")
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
            except (json.JSONDecodeError, UnicodeDecodeError, AttributeError):
                return None
    return None


def recorded_fingerprint(region) -> str | None:
    """The system fingerprint a region records: its origin's, else its proof record's."""
    origin = region.origin or {}
    if isinstance(origin.get("fingerprint"), str):
        return origin["fingerprint"]
    return None if region.proof is None else region.proof.system


def system_of(region, case: str | None, region_path: Path):
    """The System the region was made for: `case` if given (refused unless it is that system), else the case the
    region file records, else the run directory's case; ConfigError saying what to pass."""
    from certroa.errors import ConfigError
    from certroa.systems import load_case, load_recorded

    fp = recorded_fingerprint(region)
    if case is None:
        if region.origin and region.origin.get("case"):
            return load_recorded(region.origin)
        case = _case_of(region_path)
        if case is None:
            raise ConfigError("the region records no case: pass --case CASE (or --no-oracle)")
    system = load_case(case)
    if system.n != region.n:
        raise ConfigError(f"case {case!r} has n = {system.n}, the region n = {region.n}; pass the case the region "
                          "was made for")
    if fp is not None and system.fingerprint != fp:
        made = (region.origin or {}).get("name")
        raise ConfigError(f"the region was made for another system ({made or 'fingerprint ' + fp[:12] + '...'}), not "
                          f"{system.name!r}; pass the case it was made for" + (" or omit --case" if region.origin and
                                                                               region.origin.get("case") else ""))
    return system


def run(args) -> int:
    import numpy as np

    from certroa.errors import ConfigError
    from certroa.evaluation import check_region, load_points
    from certroa.regions import load_region
    from certroa.regions.trust import check

    region = load_region(args.region)
    if args.out:
        out = Path(args.out)
        if out.is_dir() or not out.parent.is_dir():
            raise ConfigError(f"--out {args.out!r}: give a CSV file in an existing directory")
    system = None if args.no_oracle else system_of(region, args.case, Path(args.region))
    names = None if system is None else list(system.state_names)
    X = load_points(args.points, region.n, names=names)
    if system is not None and region.kind == "verified":
        proof = check(region, system)
        if not proof.ok:
            raise ConfigError(f"the region says it is verified but {proof.reason}; re-prove it with `certroa recheck`")
    res = check_region(region, X, system=system)
    s = res.summary()
    print(f"region {region.name!r} (kind {region.kind}, status {region.status}), {s['states']} states"
          + ("" if system is None else f", system {system.name!r}"))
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
