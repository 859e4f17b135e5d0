"""The proposed method of `certroa run`: GP + UGFS expansion of the best verified certificate, LCB readout."""

from __future__ import annotations

import sys

import numpy as np
from tqdm.auto import tqdm

from certroa.active import expand
from certroa.certificates import sep_neighbourhood
from certroa.evaluation import evaluate_region, slices_of
from certroa.pipeline.methods.output import MethodOutput
from certroa.pipeline.methods.trust import trusted

#: verified cores the expansion may grow from, best first
CORE_ORDER = ("neural", "quadratic", "lqr")


def _history_rows(history: list[dict]) -> list[dict]:
    """Per-round records without wall times (results.json must not change between equal runs)."""
    keep = ("round", "labels", "inherited", "points", "outputscale", "lengthscale", "max_J", "candidates")
    rows = []
    for h in history:
        # rounds between `history_every` carry no ROA size (None)
        mean = h.get("roa_mean")
        row = {"queries": int(h["queries_used"]), "mean_pct": None if mean is None else float(mean),
               "slices_pct": [float(v) for v in (h.get("roa_percent") or [])]}
        row.update({k: h[k] for k in keep if k in h})
        rows.append(row)
    return rows


def choose_core(system, regions: dict, seed: int = 0, samples: int = 5_000):
    """The verified core the expansion grows from: the proven region (`trusted`, among `CORE_ORDER`) with the largest
    mean slice ROA size (a quick Monte Carlo with `samples` per slice; evaluation only, no oracle call), else the
    foundation's verified SEP ellipsoid.  Returns `(name, region)`."""
    cands = [(m, regions[m]) for m in CORE_ORDER if m in regions and trusted(regions[m], system)]
    if not cands:
        return "sep_neighbourhood", sep_neighbourhood(system)
    sizes = [evaluate_region(r, slices_of(system), samples, seed)["mean_pct"] for _, r in cands]
    return cands[int(np.argmax(sizes))]


def _query_bar(system, st, config):
    """`(callback, bar)`: a tqdm bar over the query budget, updated after every expansion round."""
    bar = tqdm(total=int(st.budget), desc=f"{system.name}: expansion queries", leave=False, file=sys.stderr,
               disable=not config.run.progress)

    def update(row):
        bar.n = int(row["queries_used"])
        post = {"round": row["round"], "points": row["points"]}
        if row.get("roa_mean") is not None:
            post["roa_%"] = round(row["roa_mean"], 1)
        bar.set_postfix(post)
        bar.refresh()
    return update, bar


def run_proposed(system, config, context) -> MethodOutput:
    """Grow the best verified core of this run (`choose_core`) with oracle queries; the LCB readout."""
    core_name, core = choose_core(system, context["regions"], seed=int(config.run.seed))
    st = config.settings.expansion
    update, bar = _query_bar(system, st, config)
    try:
        res = expand(system, core, context["oracle"], st, progress=update)
    finally:
        bar.close()
    region = res.readout
    region.name = "proposed"
    summary = {"core": core_name, "stop_reason": res.stop_reason, "rounds": len(res.history) - 1,
               "hyperparameters": {k: v for k, v in region.evidence.get("hyperparameters", {}).items()
                                   if isinstance(v, (int, float))}}
    return MethodOutput(region=region, queries=int(res.queries), history=_history_rows(res.history),
                        summary=summary, settings=res.settings,
                        artifacts={"posterior": region.posterior, "queries": res.queried})
