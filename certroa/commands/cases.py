"""`certroa cases`: the case files shipped with certroa (name, model kind, state dimension n, description)."""

from __future__ import annotations

from certroa.commands import add_command


def register(sub) -> None:
    p = add_command(
        sub, "cases", "list the shipped cases (name, kind, n, description)",
        "List the case files that ship with certroa. Every command takes one of these names or the path to a "
        "TOML case file of your own (`certroa init NAME` writes a commented template). The paper's three cases "
        "carry its published numbers in a [paper] table, which the tables and figures print beside certroa's.",
        [("certroa cases", "the shipped cases"),
         ("certroa cases --paths", "with the path of each file, to copy one as a start")])
    p.add_argument("--paths", action="store_true", help="also print the path of each case file")
    p.set_defaults(func=run)


def run(args) -> int:
    from certroa.systems.case_file import builtin_cases, case_summary

    rows = [case_summary(name) for name in builtin_cases()]
    width = max(len(r["name"]) for r in rows)
    print(f"{'name':<{width}}  {'kind':<8} {'n':>3}  description")
    for r in rows:
        print(f"{r['name']:<{width}}  {r['kind'] or '?':<8} {r['n'] if r['n'] is not None else '?':>3}  "
              f"{r['description']}")
        if args.paths:
            print(f"{'':<{width}}  {r['path']}")
    return 0
