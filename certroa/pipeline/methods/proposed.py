"""The proposed method of `certroa run`: GP expansion of the largest proven region (the union of the verified
certificates of the run, the flow certificate's boxes included), LCB readout."""

from __future__ import annotations

import sys

from tqdm.auto import tqdm

from certroa.active import expand
from certroa.certificates import sep_neighbourhood
from certroa.pipeline.methods.output import MethodOutput
from certroa.pipeline.methods.trust import trusted
from certroa.regions import Union

#: verified cores the expansion may grow from (members of the union, in this order): the flow certificate first
#: (K united with the boxes proven to flow into K, usually the largest proven set; `certroa.active.core_exit`
#: searches its boxes directly)
CORE_ORDER = ("flow", "neural", "quadratic", "lqr")


def _history_rows(history: list[dict]) -> list[dict]:
    """Per-round records without wall times (results.json must not change between equal runs)."""
    keep = ("round", "labels", "inherited", "points", "outputscale", "lengthscale", "max_J", "candidates")
    rows = []
    for h in history:
        # rounds between `history_every` carry no ROA size (None)
        mean, box = h.get("roa_mean"), h.get("box_pct")
        row = {"queries": int(h["queries_used"]), "mean_pct": None if mean is None else float(mean),
               "slices_pct": [float(v) for v in (h.get("roa_percent") or [])],
               "box_pct": None if box is None else float(box)}
        row.update({k: h[k] for k in keep if k in h})
        rows.append(row)
    return rows


def choose_core(system, regions: dict, seed: int = 0):
    """The verified core the expansion grows from: the union of every proven region of the run (`trusted`, among
    `CORE_ORDER`; a union of proven subsets of the ROA is one, `Union.of_verified`, and it is at least as large as
    each), else the foundation's verified SEP ellipsoid.  Returns `(name, region)`; `seed` is kept for callers
    (unused)."""
    cands = [(m, regions[m]) for m in CORE_ORDER if m in regions and trusted(regions[m], system)]
    if not cands:
        return "sep_neighbourhood", sep_neighbourhood(system)
    if len(cands) == 1:
        return cands[0]
    name = "union(" + ",".join(m for m, _ in cands) + ")"
    return name, Union.of_verified([r for _, r in cands], system, name="core",
                                   evidence={"members": [m for m, _ in cands]})


def _query_bar(system, st, config):
    """`(callback, bar)`: a tqdm bar over the query budget, updated after every expansion round."""
    bar = tqdm(total=int(st.budget), desc=f"{system.name}: expansion queries", leave=False, file=sys.stderr,
               disable=not config.run.progress)

    def update(row):
        bar.n = int(row["queries_used"])
        post = {"round": row["round"], "points": row["points"]}
        if row.get("box_pct") is not None:
            post["box_%"] = round(row["box_pct"], 2)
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
    summary = {"core": core_name, "preset": st.preset, "stop_reason": res.stop_reason, "rounds": len(res.history) - 1,
               "hyperparameters": {k: v for k, v in region.evidence.get("hyperparameters", {}).items()
                                   if isinstance(v, (int, float))}}
    return MethodOutput(region=region, queries=int(res.queries), history=_history_rows(res.history),
                        summary=summary, settings=res.settings,
                        artifacts={"posterior": region.posterior, "queries": res.queried})
