"""Summary numbers over slices: means, enlargement factors, and a region's full evaluation on a case.

`evaluate_region` is the one call that turns a Region into the numbers of a results file:
per-slice Monte-Carlo ROA size (paper metric), their mean, the exact-grid variant with its bracket,
and the box percentage on uniform samples of the whole window hypercube.
"""

from __future__ import annotations

import math

import numpy as np

from certroa.evaluation.montecarlo import grid_slice, mc_box, mc_slice
from certroa.evaluation.slices import Slice


def mean_pct(values: dict[str, float]) -> float:
    """Mean of per-slice percentages (NaN-free inputs); NaN for an empty dict."""
    vals = [float(v) for v in values.values() if v is not None and not math.isnan(float(v))]
    return float(np.mean(vals)) if vals else float("nan")


def enlargement(value: float, reference: float) -> float:
    """`value / reference` (the paper's "x-fold enlargement"); NaN where the reference is 0."""
    return float(value) / float(reference) if reference else float("nan")


def slice_seed(seed: int, index: int) -> int:
    """Seed of the Monte-Carlo samples of slice number `index`: independent streams, the same for every method."""
    return int(np.random.SeedSequence([int(seed), 7, int(index)]).generate_state(1)[0])


def evaluate_region(region, slices: list[Slice], samples: int, seed: int, grid: int = 0,
                    box_samples: int = 0) -> dict:
    """Every ROA size of `region`, as JSON-able numbers.

    Args:
        region: any Region of dimension `slices[0].n`.
        slices: the case's slices (see `slices_of`).
        samples: Monte-Carlo samples per slice (paper: 2e5 Case I, 1e5 otherwise).
        seed: base seed; slice k uses `slice_seed(seed, k)`, so all methods see the same points.
        grid: if > 0, also the k x k exact-grid variant per slice (`grid_slice`).
        box_samples: if > 0, also the Monte-Carlo share of the hypercube `[-w, w]^n`.

    Returns:
        `{"slices": {name: pct}, "slices_stderr": {name: se}, "mean_pct", "grid": {name: {pct, lo, hi}} | None,
        "box_pct", "box_stderr"}`.
    """
    out: dict = {"slices": {}, "slices_stderr": {}}
    for k, sl in enumerate(slices):
        est = mc_slice(region, sl, samples, slice_seed(seed, k))
        out["slices"][sl.name], out["slices_stderr"][sl.name] = est.pct, est.stderr
    out["mean_pct"] = mean_pct(out["slices"])
    out["grid"] = None
    if grid > 0:
        out["grid"] = {sl.name: {key: v for key, v in grid_slice(region, sl, grid).to_dict().items()
                                 if key in ("pct", "lo", "hi")} for sl in slices}
    out["box_pct"] = out["box_stderr"] = None
    if box_samples > 0 and slices:
        est = mc_box(region, slices[0].n, slices[0].window, box_samples, slice_seed(seed, 10_000))
        out["box_pct"], out["box_stderr"] = est.pct, est.stderr
    return out
