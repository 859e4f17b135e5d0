"""ROA comparison on one slice (paper Fig. roa_9bus): every method's region filled, the true ROA as a contour,
and one time-domain trajectory started just inside and one just outside the proposed boundary."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from certroa.evaluation.plots._style import (
    OKABE_ITO,
    UNPROVEN,
    axis_labels,
    draw_region,
    draw_truth,
    finish,
    label,
    region_mask,
    styled,
)

_START = {"inside": ("*", OKABE_ITO["green"], 14), "outside": ("o", OKABE_ITO["vermillion"], 8)}


def draw_regions(ax, regions: dict, sl, k: int = 201, labels: dict | None = None, fill: bool = True) -> list:
    """Fill every region of `{method: Region}` on slice `sl` into `ax`, largest first (small ones stay visible);
    returns the legend proxies in the order of `regions`."""
    masks = {m: region_mask(r, sl, k) for m, r in regions.items()}
    handles = {}
    for m in sorted(masks, key=lambda m: -masks[m][1].sum()):
        axis, mask = masks[m]
        status = regions[m].status
        handles[m] = draw_region(ax, axis, mask, m, label(m, status, labels), proven=status not in UNPROVEN,
                                 fill=fill)
    return [handles[m] for m in regions]


@styled
def plot_roa_comparison(regions: dict, sl, path=None, *, truth=None, trajectories: dict | None = None, k: int = 201,
                        state_labels: list[str] | None = None, labels: dict | None = None, title: str | None = None,
                        ax=None) -> Figure:
    """Every method's region on the slice `sl`, and the trajectories beside it; returns the Figure.

    Args:
        regions: `{method: Region}` drawn filled (unproven ones hatched, named "NOT PROVEN").
        sl: the `Slice` (Case I: `x1,x2`).
        path: also save the figure there.
        truth: optional `TruthMap` of the same slice: the true ROA's boundary, dashed.
        trajectories: optional `{"inside": (t (T,), X (T, n), label), "outside": (...)}` where `label` is the
            oracle's verdict (1 stable); drawn as time series of the slice's first coordinate and in the phase
            plane (only their start points when `ax` is given).
        k: grid points per axis of the membership rasters.
        state_labels: axis text per state, with units (`axis_labels(system.state_names, system.state_units)`).
        labels: legend text per method (e.g. `{"proposed": "proposed (grown from neural)"}`).
        ax: draw the slice panel into these axes (no time-domain panels) instead of a new figure.
    """
    names = state_labels or axis_labels([f"x{i + 1}" for i in range(sl.n)])
    i, j = sl.pair
    if ax is None:
        fig = Figure(figsize=(11, 5.8) if trajectories else (6.4, 6.2))
        gs = fig.add_gridspec(2, 2, width_ratios=[1.25, 1], wspace=0.3, hspace=0.45) if trajectories else None
        ax = fig.add_subplot(gs[:, 0]) if trajectories else fig.add_subplot()
        side = bool(trajectories)
    else:
        fig, gs, side = ax.figure, None, False
    handles = draw_regions(ax, regions, sl, k, labels)
    if truth is not None:
        handles.append(draw_truth(ax, truth.axis, truth.labels))
    for key, (_, X, lab) in (trajectories or {}).items():
        m, c, s = _START.get(key, ("x", "k", 8))
        (h,) = ax.plot(X[0, i], X[0, j], m, color=c, ms=s, mec="k", ls="none",
                       label=f"start {key}: {'stable' if lab == 1 else 'unstable'} (oracle)")
        handles.append(h)
    ax.plot(0, 0, "k+", ms=10)
    ax.set(xlim=(-sl.window, sl.window), ylim=(-sl.window, sl.window), xlabel=names[i], ylabel=names[j],
           title=title or f"ROA estimates on the slice ({names[i].split(' (')[0]}, {names[j].split(' (')[0]})")
    ax.set_aspect("equal")
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, framealpha=0.9)
    if side:
        _time_domain(fig, gs, trajectories, names, i, j, sl.window)
    return finish(fig, path)


def _time_domain(fig, gs, trajectories: dict, names: list[str], i: int, j: int, window: float) -> None:
    ax_t, ax_p = fig.add_subplot(gs[0, 1]), fig.add_subplot(gs[1, 1])
    for key, (t, X, lab) in trajectories.items():
        m, c, _ = _START.get(key, ("x", "k", 8))
        ax_t.plot(t, X[:, i], color=c, lw=1.2, label=f"{key} ({'stable' if lab == 1 else 'unstable'})")
        ax_p.plot(X[:, i], X[:, j], color=c, lw=0.9)
        ax_p.plot(X[0, i], X[0, j], m, color=c, mec="k")
    ax_t.set(xlabel="t (s)", ylabel=names[i], title="time-domain response")
    ax_t.legend(loc="best")
    ax_p.plot(0, 0, "k+", ms=10)
    lim = 1.6 * window
    ax_p.set(xlabel=names[i], ylabel=names[j], title="phase plane", xlim=(-lim, lim), ylim=(-lim, lim))


def boundary_point(region, sl, direction, r_max: float | None = None, iters: int = 40) -> float:
    """Radius along the unit `direction` `(2,)` of the slice where `region` first stops containing points
    (bisection between the SEP and `r_max`, default the window corner); 0 if the SEP itself is outside."""
    return float(boundary_points(region, sl, np.asarray(direction, float)[None, :], r_max, iters)[0])


def boundary_points(region, sl, directions, r_max: float | None = None, iters: int = 40) -> np.ndarray:
    """`(d,)` radii of `boundary_point` for the `(d, 2)` `directions`, all rays at once: one `contains` call per
    step for every ray (a costly rule, e.g. the LCB readout, pays its per-call overhead `iters + 3` times, not
    `d (iters + 3)` times); each ray's arithmetic is that of `boundary_point`."""
    D = np.asarray(directions, float).reshape(-1, 2)
    D = D / np.linalg.norm(D, axis=1, keepdims=True)
    hi = float(r_max if r_max is not None else np.sqrt(2) * sl.window)
    out = np.zeros(D.shape[0])
    if not bool(region.contains(sl.embed(np.zeros((1, 2))))[0]):
        return out
    far = region.contains(sl.embed(hi * D))
    out[far] = hi
    idx = np.flatnonzero(~far)
    if idx.size == 0:
        return out
    # first exit along each ray: march coarsely, then bisect the first in -> out change
    rs = np.linspace(0.0, hi, 200)
    flags = region.contains(sl.embed((rs[None, :, None] * D[idx, None, :]).reshape(-1, 2))).reshape(idx.size, -1)
    k = np.argmin(flags, axis=1)
    lo, up = rs[k - 1], rs[k]
    for _ in range(iters):
        mid = 0.5 * (lo + up)
        inside = region.contains(sl.embed(mid[:, None] * D[idx]))
        lo, up = np.where(inside, mid, lo), np.where(inside, up, mid)
    out[idx] = lo
    return out
