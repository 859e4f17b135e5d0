"""Figures, one per module.  Each function draws into `ax=` (or a new `matplotlib.figure.Figure`), returns the
Figure and saves it when given `path=`; nothing touches pyplot, the backend or rcParams (`_style.py`)."""

from certroa.evaluation.plots._style import COLORS, LABELS, axis_labels, save, watermark
from certroa.evaluation.plots.case_bars import plot_case_bars
from certroa.evaluation.plots.coverage_curve import plot_coverage_curve
from certroa.evaluation.plots.gp_section import plot_gp_section
from certroa.evaluation.plots.gp_std import plot_gp_std
from certroa.evaluation.plots.roa_comparison import boundary_point, boundary_points, draw_regions, plot_roa_comparison
from certroa.evaluation.plots.slice_grid import plot_slice_grid
from certroa.evaluation.plots.truth_map import plot_truth_map

__all__ = ["plot_roa_comparison", "boundary_point", "boundary_points", "draw_regions", "plot_gp_std", "plot_gp_section",
           "plot_slice_grid", "plot_coverage_curve", "plot_case_bars", "plot_truth_map", "axis_labels", "save",
           "watermark", "COLORS", "LABELS"]
