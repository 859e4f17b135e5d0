"""The `provenance` block of results.json: certroa and dependency versions, timestamp, machine, command line.

Like `timings` it changes between two runs with the same seed and is left out of the same-seed comparison
(`results.comparable`).
"""

from __future__ import annotations

import os
import platform
import sys
from datetime import datetime, timezone
from importlib import metadata

#: the real components whose versions can change a number (PLAN / STYLE: the libraries certroa builds on)
DEPENDENCIES = ("casadi", "cvxpy", "clarabel", "control", "numpy", "scipy", "torch", "gpytorch")


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def provenance(command: list[str] | None = None) -> dict:
    """`{"certroa", "python", "dependencies": {name: version | None}, "timestamp" (UTC, ISO 8601), "machine":
    {hostname, platform, machine, processor, cpus}, "command": [argv...]}`; `command` default `sys.argv`."""
    from certroa.version import __version__

    return {"certroa": __version__, "python": platform.python_version(),
            "dependencies": {name: _version(name) for name in DEPENDENCIES},
            "timestamp": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "machine": {"hostname": platform.node(), "platform": platform.platform(), "machine": platform.machine(),
                        "processor": platform.processor(), "cpus": os.cpu_count()},
            "command": [str(a) for a in (sys.argv if command is None else command)]}
