"""Shared by the baseline modules: run one method adapter on a case and measure it on the paper's metric."""

from __future__ import annotations

import time

import certroa
from certroa.evaluation import evaluate_region, slices_of
from certroa.oracle import SimulationOracle
from certroa.pipeline import PipelineConfig


def measure(case: str, method: str, fn, seed: int = 0, smoke: bool = False, context: dict | None = None,
            budget: int | None = None) -> dict:
    """Run `fn(system, config, context)` (a `certroa.pipeline.methods` adapter) and evaluate its region.

    Returns `{"method", "case", "status", "slices", "mean_pct", "queries", "seconds", "region", "output"}`.
    """
    import torch

    torch.set_num_threads(1)
    system = certroa.load_case(case)
    config = PipelineConfig.build(system, seed=seed, smoke=smoke, budget=budget, progress=False)
    context = context if context is not None else {"regions": {}}
    context.setdefault("oracle", SimulationOracle(system))
    t0 = time.perf_counter()
    out = fn(system, config, context)
    seconds = time.perf_counter() - t0
    ev = evaluate_region(out.region, slices_of(system), int(config.run.samples or system.evaluation.samples), seed)
    return {"method": method, "case": case, "status": out.region.status, "slices": ev["slices"],
            "mean_pct": ev["mean_pct"], "queries": out.queries, "seconds": seconds, "region": out.region,
            "output": out}
