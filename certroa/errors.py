"""certroa's exception hierarchy: every error a user can trigger derives from `CertroaError`.

Errors are raised at the boundary (case files, configs, public calls) with a message that says
what to fix, so no traceback from deep inside numpy or casadi reaches a user for bad input.

`exit_code` is the command line's exit status for each class (the table in README.md): 2 bad input (the
default), 3 a method failed (`VerificationError`, `OracleError`).
"""

from __future__ import annotations


class CertroaError(Exception):
    """Base class of every certroa error.

    `problems` lists every mistake when several were found at once (e.g. all bad keys of a case file); raise
    `SomeError(problems=[...])` to report them together, one per line.
    """

    #: exit status of the command line (README: 0 success, 1 a claim refuted, 2 bad input, 3 a method failed,
    #: 4 internal error, 130 interrupted)
    exit_code = 2

    def __init__(self, *args, problems: list[str] | None = None):
        self.problems = list(problems) if problems else [str(a) for a in args[:1]]
        if problems and not args:
            args = (self.problems[0] if len(self.problems) == 1 else
                    f"{len(self.problems)} mistakes:\n  - " + "\n  - ".join(self.problems),)
        super().__init__(*args)


class CaseError(CertroaError, ValueError):
    """A case file or system definition is malformed or physically invalid."""


class ModelError(CertroaError, ValueError):
    """The model cannot be built: no equilibrium, unstable equilibrium, frame not closed."""


class ConfigError(CertroaError, ValueError):
    """A method setting (budget, tolerance, grid, window...) is out of range."""


class VerificationError(CertroaError, RuntimeError):
    """A verifier was asked something it cannot decide (e.g. bounds unavailable), or a region cannot be trusted
    as a proven set (`certroa.regions.trust.require_verified`)."""

    exit_code = 3


class RegionFileError(CertroaError, OSError):
    """A saved region file cannot be read back."""


class OracleError(CertroaError, RuntimeError):
    """An oracle failed to label a state (integration failure, external tool error)."""

    exit_code = 3

class DependencyError(CertroaError, ImportError):
    """An optional dependency (an extra such as `certroa[andes]`) is not installed (bad setup: exit 2)."""
