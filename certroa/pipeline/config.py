"""`PipelineConfig`: the settings of one run, every stage's included, built once and passed down.

    config = PipelineConfig.build(system, seed=0, truth=True)     # `certroa run` flags as keywords
    config.run.seed, config.settings.expansion.budget

Precedence, the same for every table: defaults < the case file's table (`system.settings`, built by `load_case`)
< the smoke preset (`smoke=True`) < explicit flags.  The pipeline's `seed` replaces every stage's `seed`, and
`budget` (the `--budget` flag) is the expansion's query budget (its one home, `[expansion] budget`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from certroa.errors import ConfigError
from certroa.settings import METHODS, CaseSettings, PipelineSettings

#: smoke mode: budgets that make a whole run take about a minute on 2 cores (not for numbers you report)
SMOKE = {"samples": 20_000, "grid": 0, "box_samples": 4_000, "truth_grid": 41, "truth_box": 500, "figure_grid": 81,
         "audit_samples": 300}
#: per-stage settings in smoke mode
SMOKE_STAGES = {
    "neural": {"steps": 150, "warm_steps": 50, "samples": 2048, "sphere_samples": 256, "cegis_rounds": 0,
               "levels": 3, "verify_max_cells": 20_000, "quadratic_max_cells": 100_000, "sphere_cells": 20_000,
               "falsify_samples": 20_000},
    "expansion": {"iterations": 5, "n_init_probes": 300, "n_candidates": 4000, "fit_iters": 20, "batch": 5,
                  "history_every": 3, "history_samples": 300, "n_traj": 40, "inducing": 300, "budget": 30},
    "certificate": {"max_cells": 100_000, "rel_tol": 0.25, "sdp_rounds": 2, "bracket_samples": 5_000},
    "flow": {"max_depth": 3, "max_boxes": 1_500},
    "sos": {"degree": 2, "iterations": 2, "bisection_steps": 4, "verify_max_cells": 50_000, "verify_rel_tol": 0.25,
            "box_levels": (1.0,)},
}

__all__ = ["PipelineConfig", "METHODS", "SMOKE", "SMOKE_STAGES"]


@dataclass(frozen=True)
class PipelineConfig:
    """Everything `run_pipeline` needs: `settings`, every table's built settings after the flags; `run` is
    `settings.pipeline` (seed, methods, truth, samples, grids, figures, workers, progress); `case` the name of
    the system it was built for (`run_pipeline` refuses another)."""

    settings: CaseSettings
    case: str

    @property
    def run(self) -> PipelineSettings:
        return self.settings.pipeline

    @classmethod
    def build(cls, system, *, budget: int | None = None, **flags) -> "PipelineConfig":
        """The config of a run of `system` (its `settings`, built from the case file) with `certroa run`'s flags.

        Args:
            budget: oracle query budget of the expansion (None: `[expansion] budget`).
            **flags: any `PipelineSettings` field (None values are ignored), e.g. `seed`, `truth`, `smoke`,
                `methods` (a tuple or "lqr,neural").
        Raises:
            ConfigError: naming an unknown flag or a value out of range.
        """
        if not isinstance(getattr(system, "settings", None), CaseSettings):
            raise ConfigError("PipelineConfig.build needs the System (certroa.load_case(...)): the stages' settings "
                              "come from its case file")
        case = system.settings
        given = {k: v for k, v in flags.items() if v is not None}
        smoke = bool(given.get("smoke", case.pipeline.smoke))
        run = case.pipeline.override(**{**(SMOKE if smoke else {}), **given})
        stages = {"pipeline": run}
        for name in case.tables():
            st = stages.get(name, getattr(case, name))
            over = dict(SMOKE_STAGES.get(name, {})) if smoke else {}
            if "seed" in {f.name for f in fields(st)} and name != "pipeline":
                over["seed"] = run.seed
            if name == "expansion" and budget is not None:
                over["budget"] = budget
            stages[name] = st.override(**over)
        return cls(case.replace(**stages), system.name)

    def to_dict(self) -> dict:
        """The run's settings that change an answer (JSON-able; `results.json` `settings.pipeline`)."""
        return self.run.to_dict()
