"""`MethodOutput`: what one method adapter hands back to the pipeline.

Every adapter has the signature `run(system, config, context) -> MethodOutput`; `context` carries what earlier
methods produced (`context["regions"]`, the shared `oracle`), so the expansion can grow from the best verified
certificate.
"""

from __future__ import annotations

from dataclasses import dataclass, field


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


class MethodSkipped(Exception):
    """Raised by an adapter that does not run its stage because it cannot finish on this system (e.g. a verifier
    whose first grid is over its cell budget at this dimension, `certificates.budget`); the message is the reason,
    recorded as status `skipped` with the reason in results.json and the report.  Not an error: exit code 0."""
