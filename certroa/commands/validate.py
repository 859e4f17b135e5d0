"""`certroa validate CASE`: check a case file, every table, and report every mistake at once (exit code 2)."""

from __future__ import annotations

import sys

from certroa.errors import CertroaError
from certroa.settings import CaseSettings
from certroa.systems import load_case


def register(sub) -> None:
    p = sub.add_parser("validate", help="check a case file (model and every settings table); list every mistake")
    p.add_argument("case", help="case name (case1, case2, case3) or path to a TOML case file")
    p.set_defaults(func=run)


def run(args) -> int:
    try:
        system = load_case(args.case)
    except CertroaError as exc:
        print(f"{args.case}: {len(exc.problems)} mistake(s):", file=sys.stderr)
        for p in exc.problems:
            print(f"  - {p}", file=sys.stderr)
        return 2
    print(f"{args.case}: valid ({system.name}, n = {system.n}; tables {', '.join(CaseSettings.tables())} "
          "built and checked)")
    return 0
