"""The oracle's labels of one slice grid, filled: stable states green, the rest left light grey."""

from __future__ import annotations

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from certroa.evaluation.plots._style import OKABE_ITO, axis_labels, figure_and_axes, finish, styled

CMAP = ListedColormap(["#eeeeee", OKABE_ITO["green"]])  # unstable, stable


@styled
def plot_truth_map(tm, path=None, *, state_labels: list[str] | None = None, title: str | None = None,
                   ax=None) -> Figure:
    """`tm.labels[a, b]` (1 stable) of the slice `tm.pair` on `tm.axis`, as filled pixels; returns the Figure.

    `tm` is a `certroa.oracle.TruthSlice` or any object with `labels`, `axis`, `pair`, `window`."""
    a, b = tm.pair
    n = max(a, b) + 1
    names = state_labels or axis_labels([f"x{i + 1}" for i in range(n)])
    fig, ax = figure_and_axes(ax, (5.2, 4.6))
    half = (tm.axis[1] - tm.axis[0]) / 2
    ext = (tm.axis[0] - half, tm.axis[-1] + half, tm.axis[0] - half, tm.axis[-1] + half)
    # labels[i, j] has x_a = axis[i] on the horizontal axis: transpose for imshow's [row = y, column = x]
    ax.imshow(np.asarray(tm.labels).T, origin="lower", extent=ext, cmap=CMAP, vmin=0, vmax=1,
              interpolation="nearest", alpha=0.8)
    ax.plot(0, 0, "k+", ms=10)
    ax.set(xlabel=names[a], ylabel=names[b],
           title=title or f"oracle truth: {np.mean(tm.labels) * 100:.1f} % of the grid stable")
    ax.legend(handles=[Patch(color=CMAP(1.0), alpha=0.8, label="stable (oracle)"),
                       Patch(color=CMAP(0.0), label="unstable")], loc="upper right", fontsize=8)
    return finish(fig, path)
