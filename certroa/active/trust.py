"""Which regions the expansion may trust as proven: the one place that decides it.

Today a region is trusted when it says kind `verified` and status `verified` (only a verifier's production verdict
builds one).  When proof records are attached (issue #14, `certroa.regions.proof.check(region, system)`), this is
the one body to swap: every caller (the expansion's core, the oracle's early exit, `choose_core`) goes through it.
"""

from __future__ import annotations

from certroa.errors import ConfigError


def is_verified(region, system) -> bool:
    """True when `region` is a proven subset of `system`'s ROA (module docstring)."""
    return getattr(region, "kind", None) == "verified" and getattr(region, "status", None) == "verified"


def require_verified(region, system, what: str = "the expansion's core") -> None:
    """`ConfigError` unless `is_verified(region, system)` and the region lives in the system's state space."""
    if not is_verified(region, system):
        raise ConfigError(f"{what} must be a verified region (a proven subset of the ROA); got kind "
                          f"{getattr(region, 'kind', None)!r}, status {getattr(region, 'status', None)!r}")
    if region.n != system.n:
        raise ConfigError(f"{what} lives in R^{region.n}, the system in R^{system.n}")
