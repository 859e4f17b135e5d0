"""`certroa` command line: one sub-command per module in `certroa/commands/`.

Each command module defines `register(subparsers)` that adds its parser and sets `func(args) -> int`.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

import certroa.commands
from certroa.errors import CertroaError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="certroa", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"certroa {certroa_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    for mod in sorted(m.name for m in pkgutil.iter_modules(certroa.commands.__path__)):
        if not mod.startswith("_"):
            importlib.import_module(f"certroa.commands.{mod}").register(sub)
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
