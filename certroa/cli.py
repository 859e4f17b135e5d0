"""`certroa` command line: one sub-command per module in `certroa/commands/`.

Each command module defines `register(subparsers)` that adds its parser and sets `func(args) -> int`; a new
command is one module there and one entry in `COMMANDS`.
"""

from __future__ import annotations

import argparse
import sys

from certroa.commands import audit, check, import_case, info, report, run, truth, validate, verify
from certroa.errors import CertroaError

COMMANDS = (audit, check, import_case, info, report, run, truth, validate, verify)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="certroa", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"certroa {certroa_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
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
