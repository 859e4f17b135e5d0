"""Fig. framework: the GP's predictive standard deviation on a slice, the oracle queries, and the boundaries."""

from __future__ import annotations

from certroa.evaluation.plots._style import draw_boundary, plt, region_mask, save


def plot_gp_std(axis, sigma, sl, path, queries=None, regions: dict | None = None, k: int = 201,
                state_names: list[str] | None = None):
    """Contour map of `sigma[a, b]` (`(k, k)` on `axis` x `axis`), with `queries` `(q, n)` as stars and
    the boundaries of `regions` (`{method: Region}`); saved to `path`."""
    names = state_names or [f"x{i + 1}" for i in range(sl.n)]
    i, j = sl.pair
    fig, ax = plt.subplots(figsize=(6.4, 5.4))
    cs = ax.contourf(axis, axis, sigma.T, levels=20, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="GP predictive std  sigma(x)")
    handles = []
    for method, region in (regions or {}).items():
        ax_, mask = region_mask(region, sl, k)
        handles.append(draw_boundary(ax, ax_, mask, method, lw=2.0))
    if queries is not None and len(queries):
        (h,) = ax.plot(queries[:, i], queries[:, j], "*", color="lime", mec="k", mew=0.5, ms=9,
                       label=f"oracle queries ({len(queries)})")
        handles.append(h)
    ax.set(xlim=(axis[0], axis[-1]), ylim=(axis[0], axis[-1]), xlabel=names[i], ylabel=names[j],
           title="Probabilistic expansion: GP std and queries")
    ax.set_aspect("equal")
    if handles:
        ax.legend(handles=handles, loc="upper right", framealpha=0.9)
    return save(fig, path)
