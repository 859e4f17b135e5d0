"""certroa's exception hierarchy: every error a user can trigger derives from `CertroaError`.

Errors are raised at the boundary (case files, configs, public calls) with a message that says
what to fix, so no traceback from deep inside numpy or casadi reaches a user for bad input.
"""

from __future__ import annotations


class CertroaError(Exception):
    """Base class of every certroa error."""


class CaseError(CertroaError, ValueError):
    """A case file or system definition is malformed or physically invalid."""


class ModelError(CertroaError, ValueError):
    """The model cannot be built: no equilibrium, unstable equilibrium, frame not closed."""


class ConfigError(CertroaError, ValueError):
    """A method setting (budget, tolerance, grid, window...) is out of range."""


class VerificationError(CertroaError, RuntimeError):
    """A verifier was asked something it cannot decide (e.g. bounds unavailable)."""


class RegionFileError(CertroaError, OSError):
    """A saved region file cannot be read back."""


class OracleError(CertroaError, RuntimeError):
    """An oracle failed to label a state (integration failure, external tool error)."""


class DependencyError(CertroaError, ImportError):
    """An optional dependency (an extra such as `certroa[andes]`) is not installed."""
