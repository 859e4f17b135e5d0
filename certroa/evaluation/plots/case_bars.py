"""Fig. topo_4mg: mean ROA size per method across cases, certroa next to the paper and the true ROA."""

from __future__ import annotations

import numpy as np

from certroa.evaluation.plots._style import color, label, plt, save


def plot_case_bars(values: dict, path, paper: dict | None = None, truth: dict | None = None):
    """Grouped bars.

    Args:
        values: `{case: {method: mean_pct}}` measured by certroa.
        paper: `{case: {method: mean_pct}}` published numbers (hatched bars next to certroa's).
        truth: `{case: mean_pct}` of the true ROA (a black marker per case).
    """
    cases = list(values)
    methods = [m for m in ("lqr", "quadratic", "neural", "proposed") if any(m in values[c] for c in cases)]
    methods += sorted({m for c in cases for m in values[c]} - set(methods))
    bars = []  # (values, method, paper?)
    for m in methods:
        bars.append(([values[c].get(m) for c in cases], m, False))
        pv = [(paper or {}).get(c, {}).get(m) for c in cases]
        if any(a is not None for a in pv):
            bars.append((pv, m, True))
    width = 0.8 / max(len(bars), 1)
    fig, ax = plt.subplots(figsize=(max(6.0, 2.4 * len(cases) + 2), 4.2))
    x = np.arange(len(cases))
    for k, (v, m, is_paper) in enumerate(bars):
        v = [np.nan if a is None else a for a in v]
        pos = x - 0.4 + width * (k + 0.5)
        if is_paper:
            ax.bar(pos, v, width, color=color(m), alpha=0.45, hatch="//", edgecolor="k", lw=0.4,
                   label=f"{label(m)} (paper)")
        else:
            b = ax.bar(pos, v, width, color=color(m), label=f"{label(m)} (certroa)")
            ax.bar_label(b, fmt="%.1f", fontsize=6.5, padding=1)
    if truth:
        ax.hlines([truth.get(c, np.nan) for c in cases], x - 0.42, x + 0.42, colors="k", linestyles="--", lw=1.4,
                  label="true ROA (oracle)")
    ax.set_xticks(x, [c.replace("case", "Case ") for c in cases])
    ax.set(ylabel="ROA size (% of window, mean over slices)", title="ROA size across cases")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return save(fig, path)
