"""Fig. framework: the GP's predictive standard deviation on a slice, the oracle queries, and the region edges."""

from __future__ import annotations

from matplotlib.figure import Figure

from certroa.evaluation.plots._style import OKABE_ITO, axis_labels, figure_and_axes, finish, styled
from certroa.evaluation.plots.roa_comparison import draw_regions


@styled
def plot_gp_std(axis, sigma, sl, path=None, *, queries=None, regions: dict | None = None, k: int = 201,
                state_labels: list[str] | None = None, labels: dict | None = None, title: str | None = None,
                ax=None) -> Figure:
    """Filled contour map of `sigma[a, b]` (`(k, k)` on `axis` x `axis`, viridis), the `queries` `(q, n)` as
    stars and the edges of `regions` (`{method: Region}`); returns the Figure."""
    names = state_labels or axis_labels([f"x{i + 1}" for i in range(sl.n)])
    i, j = sl.pair
    fig, ax = figure_and_axes(ax, (6.6, 5.6))
    cs = ax.contourf(axis, axis, sigma.T, levels=20, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="GP predictive std  sigma(x)")
    handles = draw_regions(ax, regions or {}, sl, k, labels, fill=False)
    if queries is not None and len(queries):
        (h,) = ax.plot(queries[:, i], queries[:, j], "*", color=OKABE_ITO["yellow"], mec="k", mew=0.5, ms=9,
                       ls="none", label=f"oracle queries ({len(queries)})")
        handles.append(h)
    ax.set(xlim=(axis[0], axis[-1]), ylim=(axis[0], axis[-1]), xlabel=names[i], ylabel=names[j],
           title=title or "Probabilistic expansion: GP std and oracle queries")
    ax.set_aspect("equal")
    if handles:
        ax.legend(handles=handles, loc="upper right", framealpha=0.9)
    return finish(fig, path)
