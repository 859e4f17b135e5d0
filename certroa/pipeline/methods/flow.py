"""The flow method of `certroa run`: boxes proven by validated integration into the run's verified regions.

    flow    K = the union of the verified regions of the run (`CORE_ORDER` among those `trusted`, else the SEP
            ellipsoid); `certify_flow` on the case's evaluation slices (and on the window box when
            `[flow] window_box`); the region `K ∪ boxes` with its `flow` proof record.

`proven_share(readout, flow, ...)` is the statement for the proposed readout: which share of the probabilistic
region (its Monte-Carlo samples on every slice and in the window box, the same seeded samples `evaluate_region`
uses) lies in the flow region, i.e. is proven.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from certroa.certificates import sep_neighbourhood
from certroa.certificates.flow import certify_flow
from certroa.evaluation.metrics import mean_pct, slice_seed
from certroa.evaluation.montecarlo import box_samples, contains_batched
from certroa.pipeline.methods.output import MethodOutput
from certroa.pipeline.methods.trust import trusted
from certroa.regions import Union

#: verified regions of the run united into K, in the order their entry tests are tried (largest usually first)
CORE_ORDER = ("neural", "quadratic", "lqr")


def flow_core(system, regions: dict):
    """`(names, K)`: the union of the run's trusted regions (`CORE_ORDER`), else the SEP ellipsoid."""
    members = [(m, regions[m]) for m in CORE_ORDER if m in regions and trusted(regions[m], system)]
    if not members:
        return ["sep_neighbourhood"], sep_neighbourhood(system)
    if len(members) == 1:
        return [members[0][0]], members[0][1]
    return [m for m, _ in members], Union.of_verified([r for _, r in members], system, name="K")


def run_flow(system, config, context) -> MethodOutput:
    """Certify boxes of the evaluation slices (and the window box if asked) by validated integration into K."""
    st = config.settings.flow
    names, K = flow_core(system, context["regions"])
    jobs = int(config.run.n_jobs)
    # the run's executor (--executor dask) if any, else threads: the compiled kernel and numpy release the GIL;
    # results do not depend on the executor (tested)
    own = context.get("executor") is None and jobs > 1
    executor = ThreadPoolExecutor(jobs) if own else context.get("executor")
    try:
        region = certify_flow(system, K, st, slices="all", box=st.window_box, executor=executor,
                              progress=config.run.progress, name="flow")
    finally:
        if own:
            executor.shutdown()
    ev = region.evidence
    stats = ev["stats"]
    summary = {"core": names, "boxes": region.n_boxes, "integrated": stats["integrated"], "rounds": stats["rounds"],
               "box_steps": stats["box_steps"], "reasons": stats["reasons"], "window_box": bool(st.window_box)}
    return MethodOutput(region=region, summary=summary, settings=ev["settings"])


def proven_share(readout, flow, slices, samples: int, seed: int, box: int = 0) -> dict:
    """Share (%) of the probabilistic `readout` that lies in the `flow` region, on every slice's Monte-Carlo
    samples (`slice_seed(seed, k)`, as `evaluate_region`) and on `box` uniform samples of the window box; None
    where the readout holds no sample."""

    def share(X):
        inside = contains_batched(readout, X)
        # the flow region is asked about all of X, not X[inside]: membership is per state, and the run's cached
        # view (`evaluation.masks`) answers the evaluation's very arrays from its stored masks
        return None if not inside.any() else 100.0 * float(np.mean(contains_batched(flow, X)[inside]))

    out = {"slices": {sl.name: share(sl.uniform(int(samples), slice_seed(seed, k))) for k, sl in enumerate(slices)}}
    out["mean_pct"] = mean_pct({k: v for k, v in out["slices"].items() if v is not None})
    out["box_pct"] = None
    if box > 0 and slices:
        out["box_pct"] = share(box_samples(slices[0].n, slices[0].window, int(box), slice_seed(seed, 10_000)))
    mean = "n/a" if not np.isfinite(out["mean_pct"]) else f"{out['mean_pct']:.1f} %"
    boxt = "n/a" if out["box_pct"] is None else f"{out['box_pct']:.1f} %"
    out["statement"] = (f"share of the probabilistic region proven by flow: {mean} of its slice area (mean over "
                        f"slices), {boxt} of its window-box volume")
    return out
