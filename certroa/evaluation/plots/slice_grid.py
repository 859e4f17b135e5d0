"""Cases II/III figure: a grid of all 2-D slices, each with every method's boundary over the true ROA."""

from __future__ import annotations

import math

from certroa.evaluation.plots._style import draw_boundary, draw_truth, plt, region_mask, save


def plot_slice_grid(regions: dict, slices: list, path, truths: dict | None = None, k: int = 121,
                    state_names: list[str] | None = None, title: str | None = None):
    """One panel per slice; `regions` `{method: Region}`, `truths` `{slice name: TruthMap}` (optional)."""
    cols = min(5, max(3, math.ceil(math.sqrt(len(slices)))))
    if len(slices) <= 3:
        cols = len(slices)
    rows = math.ceil(len(slices) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.1 * cols, 3.0 * rows + 0.8), squeeze=False)
    names = state_names or [f"x{i + 1}" for i in range(slices[0].n)]
    handles = {}
    for ax, sl in zip(axes.ravel()[:len(slices)], slices, strict=True):
        if truths and sl.name in truths:
            handles["truth"] = draw_truth(ax, truths[sl.name].axis, truths[sl.name].labels)
        for method, region in regions.items():
            axis, mask = region_mask(region, sl, k)
            handles[method] = draw_boundary(ax, axis, mask, method, lw=1.4)
        ax.plot(0, 0, "k+", ms=7)
        i, j = sl.pair
        ax.set(xlim=(-sl.window, sl.window), ylim=(-sl.window, sl.window))
        ax.set_xlabel(names[i], labelpad=1)
        ax.set_ylabel(names[j], labelpad=1)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(slices):]:
        ax.axis("off")
    H = fig.get_figheight()  # reserve ~0.75 in at the top for the title and the legend
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.75 / H))
    fig.legend(handles=list(handles.values()), loc="upper center", ncol=len(handles), frameon=False,
               bbox_to_anchor=(0.5, 1 - 0.3 / H))
    if title:
        fig.suptitle(title, y=1 - 0.05 / H)
    return save(fig, path)
