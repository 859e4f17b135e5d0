"""`PipelineConfig`: every setting of an end-to-end run that changes an answer, and the smoke preset.

Precedence: defaults < the case file's `[pipeline]` table < explicit arguments (`certroa run` flags).
Stage settings (oracle, certificate, neural, expansion) keep their own tables and classes; the pipeline
only passes the seed, the query budget and, in smoke mode, `SMOKE_STAGE_OVERRIDES`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

from certroa.errors import ConfigError

METHODS = ("lqr", "quadratic", "neural", "proposed")

#: smoke mode: budgets that make a whole run take about a minute on 2 cores (not for numbers you report)
SMOKE = {"samples": 20_000, "grid": 0, "box_samples": 4_000, "truth_grid": 41, "truth_box": 500, "budget": 30,
         "figure_grid": 81}
#: per-stage overrides in smoke mode; only keys the stage's settings class knows are passed on
SMOKE_STAGE_OVERRIDES = {
    "neural": {"steps": 150, "warm_steps": 50, "samples": 2048, "sphere_samples": 256, "cegis_rounds": 0,
               "levels": 3, "verify_max_cells": 20_000, "quadratic_max_cells": 100_000, "sphere_cells": 20_000,
               "falsify_samples": 20_000},
    "expansion": {"iterations": 5, "n_init_probes": 300, "fit_iters": 20, "batch": 5, "history_every": 3,
                  "n_traj": 40},
    "certificate": {"max_cells": 100_000, "rel_tol": 0.25, "sdp_rounds": 2, "bracket_samples": 5_000},
}


@dataclass(frozen=True)
class PipelineConfig:
    """Settings of `run_pipeline`.

    Attributes:
        seed: seeds every stage (neural initial weights and samples, expansion, Monte-Carlo samples).
        methods: methods to run, a subset of `METHODS` (order of the tables).
        budget: oracle query budget of the expansion (None: the `[expansion]` setting, default 220).
        truth: also label the slice grids and box samples with the oracle and compare every method.
        smoke: shrink every budget (`SMOKE`, `SMOKE_STAGE_OVERRIDES`) so the run takes about a minute.
        samples: Monte-Carlo samples per slice window (None: the case's `[evaluation] samples`, the paper's counts).
        grid: k of the k x k exact-grid variant with its bracket per slice (0: skip).
        box_samples: uniform samples of the whole window hypercube for `box_pct` (0: skip).
        truth_grid: points per axis of each ground-truth slice map (oracle, `linspace(-w, w, k)`).
        truth_box: oracle-labelled uniform samples of the window hypercube.
        figures: draw the figures.
        figure_grid: points per axis of the boundary rasters in figures.
        n_jobs: oracle worker processes (1: serial).
        progress: progress bars on stderr.
    """

    seed: int = 0
    methods: tuple[str, ...] = METHODS
    budget: int | None = None
    truth: bool = False
    smoke: bool = False
    samples: int | None = None
    grid: int = 101
    box_samples: int = 20_000
    truth_grid: int = 101
    truth_box: int = 2_000
    figures: bool = True
    figure_grid: int = 161
    n_jobs: int = 1
    progress: bool = True

    def __post_init__(self):
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown or not self.methods:
            raise ConfigError(f"methods must be a non-empty subset of {METHODS}, got {list(self.methods)}")
        if self.budget is not None and int(self.budget) < 1:
            raise ConfigError(f"budget must be a positive number of oracle queries, got {self.budget}")
        if self.samples is not None and int(self.samples) < 1:
            raise ConfigError(f"samples must be >= 1, got {self.samples}")
        for name in ("grid", "box_samples", "truth_box"):
            if int(getattr(self, name)) < 0:
                raise ConfigError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("truth_grid", "figure_grid"):
            if int(getattr(self, name)) < 2:
                raise ConfigError(f"{name} must be >= 2, got {getattr(self, name)}")

    @classmethod
    def build(cls, system=None, **overrides) -> "PipelineConfig":
        """Defaults, then the case file's `[pipeline]` table, then `overrides` (None values are ignored);
        with `smoke=True` the `SMOKE` budgets replace the defaults (explicit overrides still win)."""
        table = dict((getattr(system, "settings", {}) or {}).get("pipeline", {}))
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(table) - known)
        if unknown:
            raise ConfigError(f"[pipeline]: unknown key(s) {unknown}; known: {sorted(known)}")
        given = {k: v for k, v in overrides.items() if v is not None}
        smoke = bool(given.get("smoke", table.get("smoke", False)))
        merged = {**table, **(SMOKE if smoke else {}), **given}
        if "methods" in merged:
            m = merged["methods"]
            merged["methods"] = tuple(s.strip() for s in m.split(",")) if isinstance(m, str) else tuple(m)
        return cls(**merged)

    def stage_overrides(self, stage: str, known: set[str]) -> dict:
        """Overrides the pipeline passes to a stage's settings: seed, budget, smoke shrinkage."""
        out = {}
        if self.smoke:
            out.update({k: v for k, v in SMOKE_STAGE_OVERRIDES.get(stage, {}).items() if k in known})
        if "seed" in known:
            out["seed"] = int(self.seed)
        if stage == "expansion" and self.budget is not None and "budget" in known:
            out["budget"] = int(self.budget)
        return out

    def with_(self, **kw) -> "PipelineConfig":
        return replace(self, **kw)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["methods"] = list(self.methods)
        for k in ("progress", "n_jobs"):  # do not change an answer
            d.pop(k)
        return d
