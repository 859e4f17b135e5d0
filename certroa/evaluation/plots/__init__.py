"""Figures, one per module, matplotlib's object API; each function saves a PNG and returns its path.

No global state is touched (`_style`): no backend switch, no pyplot figure, rcParams only inside each call.
"""

from certroa.evaluation.plots import case_bars, coverage_curve, gp_section, gp_std, roa_comparison, slice_grid
from certroa.evaluation.plots._style import styled
from certroa.evaluation.plots.roa_comparison import boundary_point

plot_case_bars = styled(case_bars.plot_case_bars)
plot_coverage_curve = styled(coverage_curve.plot_coverage_curve)
plot_gp_section = styled(gp_section.plot_gp_section)
plot_gp_std = styled(gp_std.plot_gp_std)
plot_roa_comparison = styled(roa_comparison.plot_roa_comparison)
plot_slice_grid = styled(slice_grid.plot_slice_grid)

__all__ = ["plot_roa_comparison", "boundary_point", "plot_gp_std", "plot_gp_section", "plot_slice_grid",
           "plot_coverage_curve", "plot_case_bars"]
