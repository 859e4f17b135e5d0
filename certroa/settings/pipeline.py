"""`PipelineSettings`: the `[pipeline]` table, every setting of an end-to-end run that is not a stage's.

The expansion's query budget is not here: its one home is `[expansion] budget` (`certroa run --budget` overrides
it).  `METHODS` names the methods a run may ask for (the adapters of `certroa.pipeline.methods`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from certroa.settings.base import Settings, ranged

METHODS = ("lqr", "quadratic", "sos", "neural", "flow", "proposed")
#: the methods of a run when none are named (`sos` is opt-in: benchmarks/results/sos.md has its run times; `flow`
#: runs before `proposed`, which grows from its region; its budgets are by dimension, `settings/flow.py`)
DEFAULT_METHODS = ("lqr", "quadratic", "neural", "flow", "proposed")


@dataclass(frozen=True)
class PipelineSettings(Settings):
    """Settings of `run_pipeline`.

    Attributes:
        seed: seeds every stage (neural initial weights and samples, expansion, Monte-Carlo samples); it replaces
            the `seed` of every stage's settings in a run.
        methods: methods to run, a subset of `METHODS` (order of the tables); in a case file a list or `"lqr,neural"`
            (default `DEFAULT_METHODS`; `sos` is opt-in).
        truth: also label the slice grids and box samples with the oracle and compare every method.
        smoke: shrink every budget (`certroa.pipeline.config.SMOKE`) so the run takes about a minute.
        samples: Monte-Carlo samples per slice window (None: the case's `[evaluation] samples`, the paper's counts).
        grid: k of the k x k exact-grid variant with its bracket per slice (0: skip).
        box_samples: uniform samples of the whole window hypercube for `box_pct` (0: skip).
        truth_grid: points per axis of each ground-truth slice map (oracle, `linspace(-w, w, k)`).
        truth_box: oracle-labelled uniform samples of the window hypercube.
        audit_samples: uniform samples of a region labelled by the oracle for its audit (`certroa audit`): the
            Clopper-Pearson bound on its unstable fraction.  13,816 reach eps = 1e-3 at confidence 1 - 1e-6 only
            when none is unstable; 25,000 reach it with up to 4 unstable (a region whose unstable fraction is about
            1e-4 then passes with probability about 0.9).  0: no audit.  These simulations are not expansion
            queries and are counted apart.
        audit_confidence: `1 - beta` of the audit bound.
        audit_methods: the methods audited (default the proposed readout; a verified region has a proof instead).
        figures: draw the figures.
        figure_grid: points per axis of the boundary rasters in figures.
        n_jobs: oracle worker processes (1: serial, -1: all cores).
        executor: where the oracle's chunks and the verifier's cells run: `serial` (this process), `dask` (a new
            local Dask cluster) or `dask=ADDRESS` (a running scheduler); answers do not depend on it.
        workers: workers of the local Dask cluster (None: one per core).
        progress: progress bars on stderr.
    """

    table: ClassVar[str] = "pipeline"

    seed: int = 0
    methods: tuple[str, ...] = DEFAULT_METHODS
    truth: bool = False
    smoke: bool = False
    samples: int | None = ranged(None, ge=1)
    grid: int = ranged(101, ge=0)
    box_samples: int = ranged(20_000, ge=0)
    truth_grid: int = ranged(101, ge=2)
    truth_box: int = ranged(2_000, ge=0)
    audit_samples: int = ranged(25_000, ge=0)
    audit_confidence: float = ranged(1 - 1e-6, gt=0, lt=1)
    audit_methods: tuple[str, ...] = ("proposed",)
    figures: bool = True
    figure_grid: int = ranged(161, ge=2)
    n_jobs: int = ranged(1, ge=-1)
    executor: str = "serial"
    workers: int | None = ranged(None, ge=1)
    progress: bool = True

    def _relations(self) -> list[str]:
        out = []
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown or not self.methods:
            out.append(f"methods must be a non-empty subset of {list(METHODS)}, got {list(self.methods)}")
        bad = [m for m in self.audit_methods if m not in METHODS]
        if bad:
            out.append(f"audit_methods must name methods of {list(METHODS)}, got {bad}")
        if self.n_jobs == 0:
            out.append("n_jobs must be >= 1 (worker processes) or -1 (all cores), got 0")
        kind, eq, address = self.executor.partition("=")
        if kind not in ("serial", "dask") or (eq and (kind == "serial" or not address.strip())):
            out.append(f"executor must be serial, dask or dask=ADDRESS (a scheduler), got {self.executor!r}")
        elif self.workers is not None and (kind == "serial" or eq):
            out.append("workers sizes a local Dask cluster: it needs executor = \"dask\" (without an address)")
        return out

    @classmethod
    def _read(cls, table: dict, problems: list[str], **context) -> dict:
        if "budget" in table:  # its one home is the expansion's table
            table.pop("budget")
            problems.append("[pipeline] budget: the query budget is set in [expansion] budget (or by "
                            "`certroa run --budget`)")
        for key in ("methods", "audit_methods"):
            if isinstance(table.get(key), str):  # "lqr,neural"
                table[key] = tuple(s.strip() for s in table[key].split(",") if s.strip())
        return table

    def override(self, **overrides) -> "PipelineSettings":
        """As `Settings.override`; `methods` may be a comma-separated string (the `--methods` flag)."""
        return super().override(**self._read(dict(overrides), []))

    def to_dict(self) -> dict:
        """JSON-able settings that change an answer (`progress`, `n_jobs`, `executor` and `workers` do not)."""
        d = super().to_dict()
        for k in ("progress", "n_jobs", "executor", "workers"):
            d.pop(k)
        return d
