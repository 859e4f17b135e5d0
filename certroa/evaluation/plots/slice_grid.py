"""Cases II/III figure: a grid of all 2-D slices, each with every method's region filled and the true ROA dashed."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from certroa.evaluation.plots._style import axis_labels, draw_truth, finish, styled
from certroa.evaluation.plots.roa_comparison import draw_regions


@styled
def plot_slice_grid(regions: dict, slices: list, path=None, *, truths: dict | None = None, k: int = 121,
                    state_labels: list[str] | None = None, labels: dict | None = None, title: str | None = None,
                    axes=None) -> Figure:
    """One panel per slice; returns the Figure.

    Args:
        regions: `{method: Region}` (unproven ones hatched, named "NOT PROVEN" in the legend).
        slices: the `Slice`s, one panel each.
        truths: optional `{slice name: TruthMap}`: the true ROA's boundary, dashed.
        state_labels: axis text per state, with units.  labels: legend text per method.
        axes: draw into these axes (one per slice, any shape) instead of a new figure.
    """
    names = state_labels or axis_labels([f"x{i + 1}" for i in range(slices[0].n)])
    if axes is None:
        cols = len(slices) if len(slices) <= 3 else min(5, max(3, math.ceil(math.sqrt(len(slices)))))
        rows = math.ceil(len(slices) / cols)
        fig = Figure(figsize=(3.3 * cols, 3.2 * rows + 1.0))
        axes = fig.subplots(rows, cols, squeeze=False)
        own = True
    else:
        axes = np.asarray(axes, dtype=object)
        fig, own = axes.ravel()[0].figure, False
    flat = axes.ravel()
    handles = []
    for ax, sl in zip(flat[:len(slices)], slices, strict=True):
        handles = draw_regions(ax, regions, sl, k, labels)
        if truths and sl.name in truths:
            handles.append(draw_truth(ax, truths[sl.name].axis, truths[sl.name].labels))
        ax.plot(0, 0, "k+", ms=7)
        i, j = sl.pair
        ax.set(xlim=(-sl.window, sl.window), ylim=(-sl.window, sl.window))
        ax.set_xlabel(names[i], labelpad=1, fontsize=8)
        ax.set_ylabel(names[j], labelpad=1, fontsize=8)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    for ax in flat[len(slices):]:
        ax.axis("off")
    if own:
        H = fig.get_figheight()  # reserve ~0.95 in at the top for the title and the legend
        fig.tight_layout(rect=(0, 0, 1, 1 - 0.95 / H))
        fig.legend(handles=handles, loc="upper center", ncol=min(len(handles), 3), frameon=False,
                   bbox_to_anchor=(0.5, 1 - 0.3 / H))
        if title:
            fig.suptitle(title, y=1 - 0.05 / H)
    else:
        flat[0].legend(handles=handles, fontsize=7)
    return finish(fig, path)
