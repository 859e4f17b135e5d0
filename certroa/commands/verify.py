"""`certroa verify CASE --V FORMULA [--level C] [--domain W]`: check a user's Lyapunov function with the sound
verifier.  Exit code 0 verified, 1 refuted (a counterexample state is printed), 3 inconclusive, 2 bad input."""

from __future__ import annotations

import json
from pathlib import Path


def register(sub) -> None:
    from certroa.commands import add_command

    p = add_command(
        sub, "verify", "prove (or refute) your Lyapunov function V at a level, or find the largest level",
        "Check a Lyapunov function you write as a formula with certroa's sound cell verifier: it proves "
        "grad V . f < 0 on the sublevel set {V <= c} inside the domain box (outside a verified SEP neighbourhood), "
        "or finds a counterexample state. Without --level it searches the largest level it can prove. Exit code "
        "0 verified, 1 refuted (the counterexample is printed), 3 inconclusive, 2 bad input.",
        [("certroa verify case1 --V \"x1**2 + x1*x2 + 2*x2**2\"", "the largest level this V proves on Case I"),
         ("certroa verify mygrid.toml --V \"x1**2 + x2**2 + x3**2 + x4**2\" --level 0.05 --out v.npz",
          "one level, the region saved for `certroa check` / `certroa export`")])
    p.add_argument("case", help="case name (`certroa cases`) or path to a TOML case file")
    p.add_argument("--V", required=True, dest="V", help="V as a formula over the states x1..xn, e.g. "
                   "\"x1**2 + x1*x2 + 2*x2**2\"")
    p.add_argument("--level", type=float, default=None, help="level c to prove (default: largest-level search)")
    p.add_argument("--domain", default=None, help="domain box D: a half-width W ([-W, W]^n), n half-widths "
                   "\"w1,...,wn\", or \"lo1,...,lon:hi1,...,hin\" (default: the case's evaluation window)")
    p.add_argument("--max-cells", type=int, default=None, help="verifier cells per call (default 1e6)")
    p.add_argument("--out", default=None, help="write the region (.npz, `certroa.load_region`)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def parse_domain(text: str | None, n: int):
    """`None`, a half-width, n half-widths, or `lo:hi` lists (see the --domain help) as `resolve_domain` input."""
    from certroa.errors import ConfigError

    if text is None:
        return None
    try:
        if ":" in text:
            lo, hi = ([float(v) for v in part.split(",")] for part in text.split(":"))
            return lo, hi
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise ConfigError(f"--domain {text!r}: give W, w1,...,wn or lo1,...,lon:hi1,...,hin (numbers)") from None
    if len(vals) == 1:
        return vals[0]
    if len(vals) != n:
        raise ConfigError(f"--domain {text!r}: {len(vals)} half-widths for n = {n} states")
    return [-v for v in vals], vals


def run(args) -> int:
    from dataclasses import replace

    import numpy as np

    from certroa.certificates.expression import ExpressionSettings, verify_expression
    from certroa.systems import load_case

    if args.out and Path(args.out).is_dir():  # checked before any work
        from certroa.errors import ConfigError

        raise ConfigError(f"--out {args.out!r} is a directory; give a file name such as region.npz")
    system = load_case(args.case)
    s = ExpressionSettings()
    if args.max_cells is not None:
        s = replace(s, max_cells=args.max_cells)
    res = verify_expression(system, args.V, level=args.level, domain=parse_domain(args.domain, system.n), settings=s)
    lo, hi = res.domain
    if args.json:
        print(json.dumps({"status": res.status, "level": res.level, "reason": res.reason,
                          "counterexample": None if res.counterexample is None else res.counterexample.tolist(),
                          "counterexample_level": res.counterexample_level, "domain": [lo.tolist(), hi.tolist()],
                          "history": res.history, "time_s": res.time_s}))
    else:
        print(f"case {system.name}: V = {args.V}")
        print(f"  domain D = [{np.array2string(lo, precision=4)}, {np.array2string(hi, precision=4)}]")
        print(f"  status {res.status} at level c = {res.level:.6g} ({res.reason})")
        if res.counterexample is not None:
            print(f"  counterexample (V <= {res.counterexample_level:.6g}, Vdot >= 0, outside the SEP set): "
                  f"{np.array2string(res.counterexample, precision=6)}")
        print(f"  {len(res.history)} verifier call(s), {res.time_s:.1f} s")
    if args.out:
        print(f"wrote {res.region.save(args.out, system=system)}")
    return res.exit_code
