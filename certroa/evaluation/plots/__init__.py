"""Figures, one per module, matplotlib with the Agg backend; each function saves a PNG and returns its path."""

from certroa.evaluation.plots.case_bars import plot_case_bars
from certroa.evaluation.plots.coverage_curve import plot_coverage_curve
from certroa.evaluation.plots.gp_section import plot_gp_section
from certroa.evaluation.plots.gp_std import plot_gp_std
from certroa.evaluation.plots.roa_comparison import boundary_point, plot_roa_comparison
from certroa.evaluation.plots.slice_grid import plot_slice_grid

__all__ = ["plot_roa_comparison", "boundary_point", "plot_gp_std", "plot_gp_section", "plot_slice_grid",
           "plot_coverage_curve", "plot_case_bars"]
