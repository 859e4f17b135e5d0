"""`certroa validate CASE`: check a case file, every table, and report every mistake at once (exit code 2)."""

from __future__ import annotations

import sys

from certroa.errors import CertroaError
from certroa.settings import CaseSettings
from certroa.systems import load_case


def register(sub) -> None:
    from certroa.commands import add_command

    p = add_command(
        sub, "validate", "check a case file (model and every settings table); list every mistake",
        "Load a case file the way every command does: the model is built (the SEP found and checked to be "
        "asymptotically stable) and every stage table is checked for unknown keys, types and ranges. All mistakes "
        "are listed at once; the exit code is 2 when there is any, 0 when the file is valid.",
        [("certroa validate mygrid.toml", "check your own case file"),
         ("certroa validate case3", "a shipped case")])
    p.add_argument("case", help="case name (`certroa cases`) or path to a TOML case file")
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
