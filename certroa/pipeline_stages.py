"""Adapters from the pipeline to each stage's public API: one function per method, same signature.

    run_<method>(system, config, context) -> MethodOutput

`context` carries what earlier methods produced (`context["regions"]`, the shared `oracle`), so the
expansion can grow from the best verified certificate.  A stage that is not installed (or not built yet)
raises `StageUnavailable`; the pipeline records the method as `unavailable` with that message.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field, fields

from certroa.errors import CertroaError


class StageUnavailable(CertroaError, RuntimeError):
    """A method's stage cannot be imported or lacks the public function the pipeline calls."""


@dataclass
class MethodOutput:
    """What one method hands back to the pipeline.

    Attributes:
        region: the Region (kind `verified` for proven certificates, `probabilistic` for the expansion).
        queries: oracle queries spent (None where none apply).
        history: per-round records (expansion), each a dict with at least `queries` and `mean_pct`.
        summary: a few JSON-able facts for results.json (level, variant, verdict...).
        settings: the stage settings used (JSON-able), written into results.json.
        artifacts: objects for figures only (GP posterior, query points); never serialized.
    """

    region: object
    queries: int | None = None
    history: list | None = None
    summary: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    artifacts: dict = field(default_factory=dict)


def require(module: str, attr: str, issue: str):
    """`module.attr`, or `StageUnavailable` naming what is missing."""
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise StageUnavailable(f"{module} cannot be imported ({exc}); {issue}") from None
    if not hasattr(mod, attr):
        raise StageUnavailable(f"{module}.{attr} does not exist yet ({issue})")
    return getattr(mod, attr)


def known_fields(cls) -> set[str]:
    return {f.name for f in fields(cls)}


def default_oracle(system, n_jobs: int = 1):
    """The case's simulation oracle (`[oracle]` table of the case file, else the paper preset)."""
    SimulationOracle = require("certroa.oracle", "SimulationOracle", "the oracle of issue 3")
    return SimulationOracle(system, n_jobs=n_jobs)


def _settings_dict(s) -> dict:
    for attr in ("to_dict", "as_dict"):
        if hasattr(s, attr):
            return getattr(s, attr)()
    from dataclasses import asdict, is_dataclass

    return asdict(s) if is_dataclass(s) else dict(s or {})
