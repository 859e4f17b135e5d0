"""`trusted(region, system)`: may a method of the run build on an earlier method's region (a core, a warm start)?

The one question every adapter asks, answered by the proof record (`certroa.regions.trust.require_verified`), never
by the `kind` label alone.
"""

from __future__ import annotations

from certroa.errors import VerificationError
from certroa.regions.trust import require_verified


def trusted(region, system) -> bool:
    """True when `region` is a proven subset of `system`'s ROA (kind verified and a valid proof record for it)."""
    try:
        require_verified(region, system)
    except VerificationError:
        return False
    return True
