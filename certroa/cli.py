"""The `certroa` command line (one module per sub-command in `certroa/commands/`, listed in `COMMANDS`).

Exit codes, the same for every sub-command (README.md): 0 success, 1 a claim refuted (a claimed state is unstable,
a certificate refuted), 2 bad input (case file, points file, region file, flags; argparse's usage errors too),
3 a method failed or could not decide (a failed method of `run`, an inconclusive `verify` / `recheck`),
4 internal error (a bug: one line, the traceback with CERTROA_DEBUG=1), 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback

from certroa.commands import (
    cases,
    check,
    export,
    import_case,
    info,
    init,
    recheck,
    report,
    run,
    truth,
    validate,
    verify,
)
from certroa.errors import CertroaError

COMMANDS = (cases, init, validate, info, run, report, check, recheck, truth, verify, export, import_case)
#: the exit codes of every sub-command (module docstring)
EXIT_CODES = {"success": 0, "refuted": 1, "bad_input": 2, "failed": 3, "internal": 4, "interrupted": 130}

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
    """Run one sub-command; returns its exit code (module docstring), never raises (but SystemExit of --help)."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # argparse printed the usage error (2), or --help / --version (0)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else EXIT_CODES["bad_input"])
    args.argv = list(sys.argv[1:] if argv is None else argv)  # the command line, for provenance
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("certroa: interrupted", file=sys.stderr)
        return EXIT_CODES["interrupted"]
    except CertroaError as exc:
        print(f"certroa: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except Exception as exc:  # noqa: BLE001  a bug: one line for the user, the traceback on request
        if os.environ.get("CERTROA_DEBUG", "") not in ("", "0"):
            traceback.print_exc(file=sys.stderr)
        print(f"certroa: internal error ({type(exc).__name__}: {str(exc)[:200]}); this is a bug in certroa: please "
              "report it with the command line (CERTROA_DEBUG=1 prints the traceback)", file=sys.stderr)
        return EXIT_CODES["internal"]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
