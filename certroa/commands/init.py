"""`certroa init NAME [--kind smib|network|generic]`: write a commented case-file template that loads as written."""

from __future__ import annotations

from pathlib import Path

from certroa.commands import add_command


def register(sub) -> None:
    p = add_command(
        sub, "init", "write a commented case-file template (NAME.toml)",
        "Write a new case file NAME.toml for a model of the given kind: a single GFM unit against an infinite bus "
        "(smib), GFM units on a line network (network), or any vector field written as equations (generic). "
        "Every key is explained beside it and the file loads and validates as written; edit the numbers, then "
        "check it with `certroa validate` and run it with `certroa run`.",
        [("certroa init mygrid --kind network", "three GFM units on a meshed network, to edit"),
         ("certroa init pendulum --kind generic --out cases/pendulum.toml", "a vector field from equations")])
    p.add_argument("name", help="case name (also the file name unless --out is given)")
    p.add_argument("--kind", choices=("smib", "network", "generic"), default="network",
                   help="model kind (default network)")
    p.add_argument("--out", default=None, help="file to write (default NAME.toml in the current directory)")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.set_defaults(func=run)


def run(args) -> int:
    from certroa.errors import CaseError
    from certroa.systems import load_case
    from certroa.systems.templates import case_template

    out = Path(args.out or f"{args.name}.toml")
    if out.exists() and not args.force:
        raise CaseError(f"{out} exists; pass --force to overwrite it")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(case_template(args.name, args.kind, file=str(out)))
    s = load_case(out)  # the template must load as written
    print(f"wrote {out}: {args.kind} case {s.name!r}, n = {s.n} ({', '.join(s.state_names)})")
    print(f"next: edit it, then `certroa validate {out}` and `certroa run {out} --smoke`")
    return 0
