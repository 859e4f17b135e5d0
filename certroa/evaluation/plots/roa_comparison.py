"""Case I figure (paper Fig. roa_9bus): every method's ROA on the slice, with one time-domain trajectory
started just inside and one just outside the proposed boundary."""

from __future__ import annotations

import numpy as np

from certroa.evaluation.plots._style import draw_boundary, draw_truth, plt, region_mask, save


def plot_roa_comparison(regions: dict, sl, path, truth=None, trajectories: dict | None = None, k: int = 201,
                        state_names: list[str] | None = None):
    """Draw the comparison and save it to `path`.

    Args:
        regions: `{method: Region}` drawn as boundaries on the slice `sl`.
        sl: the `Slice` (Case I: `x1,x2`).
        truth: optional `TruthMap` of the same slice, drawn as the background.
        trajectories: optional `{"inside": (t (T,), X (T, n), label), "outside": (...)}` where `label` is the
            oracle's verdict (1 stable); drawn as time series of the two slice coordinates and in the phase plane.
        k: grid resolution of the boundaries.
    """
    names = state_names or [f"x{i + 1}" for i in range(sl.n)]
    i, j = sl.pair
    fig = plt.figure(figsize=(11, 5.8))
    gs = fig.add_gridspec(2, 2, width_ratios=[1.25, 1], wspace=0.28, hspace=0.4)
    ax = fig.add_subplot(gs[:, 0])
    handles = []
    if truth is not None:
        handles.append(draw_truth(ax, truth.axis, truth.labels))
    for method, region in regions.items():
        axis, mask = region_mask(region, sl, k)
        handles.append(draw_boundary(ax, axis, mask, method))
    styles = {"inside": ("*", "tab:green", 14), "outside": ("o", "tab:red", 8)}
    if trajectories:
        for key, (_, X, lab) in trajectories.items():
            m, c, s = styles.get(key, ("x", "k", 8))
            verdict = "stable" if lab == 1 else "unstable"
            (h,) = ax.plot(X[0, i], X[0, j], m, color=c, ms=s, mec="k", label=f"start {key}: {verdict}")
            handles.append(h)
    ax.plot(0, 0, "k+", ms=10)
    ax.set(xlim=(-sl.window, sl.window), ylim=(-sl.window, sl.window), xlabel=names[i], ylabel=names[j],
           title=f"ROA estimates on slice ({names[i]}, {names[j]})")
    ax.set_aspect("equal")
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3, framealpha=0.9)
    if trajectories:
        ax_t = fig.add_subplot(gs[0, 1])
        ax_p = fig.add_subplot(gs[1, 1])
        for key, (t, X, lab) in trajectories.items():
            c = styles.get(key, ("x", "k", 8))[1]
            ax_t.plot(t, X[:, i], color=c, lw=1.2, label=f"{key} ({'stable' if lab == 1 else 'unstable'})")
            ax_p.plot(X[:, i], X[:, j], color=c, lw=0.9)
            ax_p.plot(X[0, i], X[0, j], styles.get(key, ("x",))[0], color=c, mec="k")
        ax_t.set(xlabel="t (s)", ylabel=names[i], title="time-domain response")
        ax_t.legend(loc="best")
        ax_p.plot(0, 0, "k+", ms=10)
        lim = 1.6 * sl.window
        ax_p.set(xlabel=names[i], ylabel=names[j], title="phase plane", xlim=(-lim, lim),
                 ylim=(-lim, lim))
    return save(fig, path)


def boundary_point(region, sl, direction, r_max: float | None = None, iters: int = 40) -> float:
    """Radius along the unit `direction` `(2,)` of the slice where `region` first stops containing points
    (bisection between the SEP and `r_max`, default the window corner); 0 if the SEP itself is outside."""
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    hi = float(r_max if r_max is not None else np.sqrt(2) * sl.window)
    inside = lambda r: bool(region.contains(sl.embed((r * d)[None, :]))[0])  # noqa: E731
    if not inside(0.0):
        return 0.0
    if inside(hi):
        return hi
    # first exit along the ray: march coarsely, then bisect the first in -> out change
    rs = np.linspace(0.0, hi, 200)
    flags = region.contains(sl.embed(rs[:, None] * d[None, :]))
    k = int(np.argmin(flags))
    lo, hi = rs[k - 1], rs[k]
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if inside(mid) else (lo, mid)
    return lo
