"""Evaluation: slice windows, the paper's Monte-Carlo ROA size, ground-truth comparison, certificate checks.

Plots live in `certroa.evaluation.plots` (one figure per module; matplotlib's object API, no global state).
The paper's published numbers are data of the case file (`[paper]`, `certroa.settings.PaperSettings`).
"""

from certroa.evaluation.check import CheckResult, check_region, load_points
from certroa.evaluation.metrics import enlargement, evaluate_region, mean_pct, slice_seed
from certroa.evaluation.montecarlo import AreaEstimate, box_samples, grid_slice, mc_box, mc_slice
from certroa.evaluation.slices import Slice, slice_by_name, slices_of
from certroa.evaluation.truth import TruthComparison, TruthMap, compare_box, compare_labels, compare_slice

__all__ = ["Slice", "slices_of", "slice_by_name", "AreaEstimate", "mc_slice", "mc_box", "grid_slice", "box_samples",
           "evaluate_region", "mean_pct", "enlargement", "slice_seed", "TruthMap", "TruthComparison",
           "compare_slice", "compare_box", "compare_labels", "check_region", "load_points", "CheckResult"]
