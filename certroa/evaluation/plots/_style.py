"""Shared figure conventions: one colour per method, region masks on a slice grid, saving; no global state.

Figures are made with matplotlib's object API (`matplotlib.figure.Figure`), never pyplot: importing or drawing
switches no backend and registers no figure, so inline plots in a notebook keep working, and a figure is a file
(saving a Figure needs no display).  The style (`STYLE`) is applied inside `matplotlib.rc_context` around each
public plot function (`styled`), so the caller's rcParams are left as they were.
"""

from __future__ import annotations

import functools
from pathlib import Path

import matplotlib
import matplotlib.colors
import matplotlib.lines
import matplotlib.patches
import numpy as np
from matplotlib.figure import Figure

from certroa.evaluation.montecarlo import contains_batched

COLORS = {"lqr": "tab:orange", "quadratic": "tab:purple", "neural": "tab:blue", "proposed": "tab:green",
          "grid_simulation": "tab:brown", "truth": "0.55"}
LABELS = {"lqr": "LQR", "quadratic": "optimised quadratic", "neural": "neural (Lipschitz)", "proposed": "proposed",
          "grid_simulation": "grid simulation", "truth": "true ROA (oracle)"}
TRUTH_CMAP = matplotlib.colors.ListedColormap(["#f4d6d6", "#dcefdc"])  # unstable, stable

#: rcParams of certroa's figures, set only inside `styled` plot functions
STYLE = {"font.size": 10, "axes.titlesize": 10, "legend.fontsize": 8, "figure.dpi": 110}


def styled(fn):
    """Run a plot function inside `matplotlib.rc_context(STYLE)` (the caller's rcParams are restored after)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with matplotlib.rc_context(STYLE):
            return fn(*args, **kwargs)
    return wrapper


class _Figures:
    """The two figure constructors the plot modules call, on the object API (a `Figure` no pyplot tracks)."""

    @staticmethod
    def subplots(*args, figsize=None, **kwargs):
        fig = Figure(figsize=figsize)
        return fig, fig.subplots(*args, **kwargs)

    @staticmethod
    def figure(figsize=None, **kwargs):
        return Figure(figsize=figsize, **kwargs)


plt = _Figures()  # the name the plot modules use; not pyplot


def color(method: str) -> str:
    return COLORS.get(method, "k")


def label(method: str) -> str:
    return LABELS.get(method, method)


def region_mask(region, sl, k: int = 161) -> tuple[np.ndarray, np.ndarray]:
    """`(axis (k,), mask (k, k) bool)` of `region` on a k x k cell-centre grid of slice `sl`, `[a, b]` indexing."""
    axis = sl.axis(k)
    return axis, contains_batched(region, sl.grid(axis)).reshape(k, k)


def draw_boundary(ax, axis: np.ndarray, mask: np.ndarray, method: str, lw: float = 1.8):
    """Contour of a `[a, b]`-indexed mask (first coordinate on the horizontal axis); legend proxy returned."""
    if mask.any() and not mask.all():
        ax.contour(axis, axis, mask.T.astype(float), levels=[0.5], colors=[color(method)], linewidths=lw)
    return matplotlib.lines.Line2D([], [], color=color(method), lw=lw, label=label(method))


def draw_truth(ax, axis: np.ndarray, labels: np.ndarray):
    """Background of a truth map (`labels[a, b]`, 1 stable), green stable / red unstable."""
    h = (axis[1] - axis[0]) / 2
    ax.imshow(labels.T.astype(float), origin="lower", cmap=TRUTH_CMAP, vmin=0, vmax=1, interpolation="nearest",
              extent=(axis[0] - h, axis[-1] + h, axis[0] - h, axis[-1] + h), aspect="auto")
    return matplotlib.patches.Patch(facecolor=TRUTH_CMAP(1.0), edgecolor="0.6", label=label("truth"))


def save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight", dpi=130)
    return path
