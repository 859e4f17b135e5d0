"""The `certroa` command line (one module per sub-command in `certroa/commands/`, listed in `COMMANDS`)."""

from __future__ import annotations

import argparse
import sys

from certroa.commands import (
    cases,
    check,
    export,
    import_case,
    info,
    init,
    report,
    run,
    truth,
    validate,
    verify,
)
from certroa.errors import CertroaError

COMMANDS = (cases, init, validate, info, run, report, check, truth, verify, export, import_case)

DESCRIPTION = """\
Certified and probabilistically expanded regions of attraction (ROA) of grid-forming inverter networks:
Lyapunov certificates proven by a sound cell verifier, a GP-guided expansion that spends time-domain
simulations (the oracle), and every estimate measured against the oracle's ground truth."""

EPILOG = """\
a first session:
  certroa cases                           # the shipped cases
  certroa init mygrid --kind network      # a commented case file of your own (mygrid.toml)
  certroa validate mygrid.toml            # every mistake of the file at once
  certroa run case1 --smoke --truth       # every method, tables and figures in runs/case1 (about a minute)

`certroa COMMAND --help` explains a command with examples."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="certroa", description=DESCRIPTION, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"certroa {certroa_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.register(sub)
    return parser


def certroa_version() -> str:
    from certroa import __version__

    return __version__


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CertroaError as exc:
        print(f"certroa: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
