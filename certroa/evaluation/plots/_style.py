"""Shared figure conventions: a colour-blind-safe colour per method, filled regions, legend proxies, saving.

No global state: figures are `matplotlib.figure.Figure` objects (never pyplot's registry), the look is applied
with `matplotlib.rc_context(STYLE)` around drawing and saving only, and no backend is selected, so importing
certroa changes nothing in a user's matplotlib session (a notebook's inline backend keeps working).  Every plot
function takes `ax=` (draw into a user's axes) and returns the Figure; `path=` also saves it.
"""

from __future__ import annotations

import functools
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from certroa.evaluation.montecarlo import contains_batched

#: Okabe & Ito's palette, distinguishable with every common colour-vision deficiency
OKABE_ITO = {"orange": "#E69F00", "sky": "#56B4E9", "green": "#009E73", "yellow": "#F0E442", "blue": "#0072B2",
             "vermillion": "#D55E00", "purple": "#CC79A7", "black": "#000000", "grey": "#999999"}
COLORS = {"lqr": OKABE_ITO["orange"], "quadratic": OKABE_ITO["purple"], "neural": OKABE_ITO["blue"],
          "proposed": OKABE_ITO["green"], "sos": OKABE_ITO["vermillion"], "expression": OKABE_ITO["sky"],
          "flow": OKABE_ITO["grey"], "grid_simulation": OKABE_ITO["yellow"], "truth": OKABE_ITO["black"]}
LABELS = {"lqr": "LQR (lyap, Q = I)", "quadratic": "optimised quadratic", "neural": "neural",
          "proposed": "proposed (GP readout)", "sos": "SOS", "grid_simulation": "grid simulation",
          "flow": "flow (validated integration)",
          "truth": "true ROA (oracle)"}
#: region statuses that are not a proof: drawn hatched and named so, never as a plain region
UNPROVEN = ("refuted", "inconclusive")
STYLE = {"font.size": 10, "axes.titlesize": 10, "legend.fontsize": 8, "figure.dpi": 110, "savefig.dpi": 130,
         "savefig.bbox": "tight", "hatch.linewidth": 0.8}
SMOKE_TEXT = "SMOKE RUN\nshrunk budgets, not for reporting"


def styled(fn):
    """Run a plot function inside `rc_context(STYLE)` (the style never leaks into the caller's session)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with mpl.rc_context(STYLE):
            return fn(*args, **kwargs)
    return wrapper


def color(method: str) -> str:
    return COLORS.get(method, OKABE_ITO["grey"])


def label(method: str, status: str | None = None, labels: dict | None = None) -> str:
    """Legend text of `method`: `labels[method]` or the default name, with "not proven" for an unproven status."""
    text = (labels or {}).get(method, LABELS.get(method, method))
    return f"{text}: NOT PROVEN ({status})" if status in UNPROVEN else text


def figure_and_axes(ax=None, figsize=(6.4, 4.8)):
    """`(fig, ax)`: the caller's axes and their figure, or a new Figure (object API, no pyplot) with one axes."""
    if ax is not None:
        return ax.figure, ax
    fig = Figure(figsize=figsize)
    return fig, fig.add_subplot()


def axis_labels(names, units=None) -> list[str]:
    """Axis texts `"x1 = dd1 (rad)"` from state names and units (either may be missing)."""
    names = list(names)
    units = list(units) if units else [""] * len(names)
    out = []
    for i, (name, unit) in enumerate(zip(names, units, strict=True)):
        x = f"x{i + 1}"
        text = name if name.startswith(x) else f"{x} = {name}"
        out.append(f"{text} ({unit})" if unit else text)
    return out


def region_mask(region, sl, k: int = 161) -> tuple[np.ndarray, np.ndarray]:
    """`(axis (k,), mask (k, k) bool)` of `region` on a k x k cell-centre grid of slice `sl`, `[a, b]` indexing."""
    axis = sl.axis(k)
    return axis, contains_batched(region, sl.grid(axis)).reshape(k, k)


def draw_region(ax, axis: np.ndarray, mask: np.ndarray, method: str, text: str, proven: bool = True,
                fill: bool = True, lw: float = 1.6):
    """A membership raster `mask[a, b]` (first coordinate horizontal) as a filled, semi-transparent area with its
    edge; hatched and unfilled when `proven` is False.  Returns the legend proxy."""
    c = color(method)
    Z = mask.T.astype(float)
    if mask.any():
        if fill and proven:
            ax.contourf(axis, axis, Z, levels=[0.5, 1.5], colors=[c], alpha=0.3)
        elif fill:
            ax.contourf(axis, axis, Z, levels=[0.5, 1.5], colors="none", hatches=["////"])
        if not mask.all():
            ax.contour(axis, axis, Z, levels=[0.5], colors=[c], linewidths=lw,
                       linestyles="solid" if proven else "dashed")
    if not proven:
        return Patch(facecolor="none", edgecolor=c, hatch="////", lw=lw, ls="--", label=text)
    if not fill:
        return Line2D([], [], color=c, lw=lw, label=text)
    return Patch(facecolor=mpl.colors.to_rgba(c, 0.3), edgecolor=c, lw=lw, label=text)


def draw_truth(ax, axis: np.ndarray, labels: np.ndarray, text: str | None = None):
    """The true ROA of a truth map (`labels[a, b]`, 1 stable) as a black dashed contour; legend proxy returned."""
    lab = np.asarray(labels, float).T
    if lab.any() and not lab.all():
        ax.contour(axis, axis, lab, levels=[0.5], colors=[color("truth")], linewidths=1.4, linestyles="dashed")
    return Line2D([], [], color=color("truth"), lw=1.4, ls="--", label=text or LABELS["truth"])


def watermark(fig, text: str = SMOKE_TEXT) -> None:
    """A large diagonal note across the figure (smoke runs: the numbers are not results)."""
    fig.text(0.5, 0.5, text, rotation=25, ha="center", va="center", ma="center", fontsize=18, color="0.35",
             alpha=0.22, zorder=1000)


def save(fig, path: str | Path) -> Path:
    """Write `fig` to `path` (format from the suffix, parents created) in the shared style; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with mpl.rc_context(STYLE):
        fig.savefig(path)
    return path


def finish(fig, path=None):
    """Save `fig` when a path is given; return the figure."""
    if path is not None:
        save(fig, path)
    return fig
