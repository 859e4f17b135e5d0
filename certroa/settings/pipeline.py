"""`PipelineSettings`: the `[pipeline]` table, every setting of an end-to-end run that is not a stage's.

The expansion's query budget is not here: its one home is `[expansion] budget` (`certroa run --budget` overrides
it).  `METHODS` names the methods a run may ask for (the adapters of `certroa.pipeline.methods`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from certroa.settings.base import Settings, ranged

METHODS = ("lqr", "quadratic", "sos", "neural", "proposed")


@dataclass(frozen=True)
class PipelineSettings(Settings):
    """Settings of `run_pipeline`.

    Attributes:
        seed: seeds every stage (neural initial weights and samples, expansion, Monte-Carlo samples); it replaces
            the `seed` of every stage's settings in a run.
        methods: methods to run, a subset of `METHODS` (order of the tables); in a case file a list or `"lqr,neural"`.
        truth: also label the slice grids and box samples with the oracle and compare every method.
        smoke: shrink every budget (`certroa.pipeline.config.SMOKE`) so the run takes about a minute.
        samples: Monte-Carlo samples per slice window (None: the case's `[evaluation] samples`, the paper's counts).
        grid: k of the k x k exact-grid variant with its bracket per slice (0: skip).
        box_samples: uniform samples of the whole window hypercube for `box_pct` (0: skip).
        truth_grid: points per axis of each ground-truth slice map (oracle, `linspace(-w, w, k)`).
        truth_box: oracle-labelled uniform samples of the window hypercube.
        figures: draw the figures.
        figure_grid: points per axis of the boundary rasters in figures.
        n_jobs: oracle worker processes (1: serial, -1: all cores).
        progress: progress bars on stderr.
    """

    table: ClassVar[str] = "pipeline"

    seed: int = 0
    methods: tuple[str, ...] = METHODS
    truth: bool = False
    smoke: bool = False
    samples: int | None = ranged(None, ge=1)
    grid: int = ranged(101, ge=0)
    box_samples: int = ranged(20_000, ge=0)
    truth_grid: int = ranged(101, ge=2)
    truth_box: int = ranged(2_000, ge=0)
    figures: bool = True
    figure_grid: int = ranged(161, ge=2)
    n_jobs: int = ranged(1, ge=-1)
    progress: bool = True

    def _relations(self) -> list[str]:
        out = []
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown or not self.methods:
            out.append(f"methods must be a non-empty subset of {list(METHODS)}, got {list(self.methods)}")
        if self.n_jobs == 0:
            out.append("n_jobs must be >= 1 (worker processes) or -1 (all cores), got 0")
        return out

    @classmethod
    def _read(cls, table: dict, problems: list[str], **context) -> dict:
        if "budget" in table:  # its one home is the expansion's table
            table.pop("budget")
            problems.append("[pipeline] budget: the query budget is set in [expansion] budget (or by "
                            "`certroa run --budget`)")
        if isinstance(table.get("methods"), str):  # "lqr,neural"
            table["methods"] = tuple(s.strip() for s in table["methods"].split(","))
        return table

    def override(self, **overrides) -> "PipelineSettings":
        """As `Settings.override`; `methods` may be a comma-separated string (the `--methods` flag)."""
        return super().override(**self._read(dict(overrides), []))

    def to_dict(self) -> dict:
        """JSON-able settings that change an answer (`progress` and `n_jobs` do not)."""
        d = super().to_dict()
        for k in ("progress", "n_jobs"):
            d.pop(k)
        return d
