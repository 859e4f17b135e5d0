"""Fig. topo_4mg: mean ROA size per method across cases, certroa next to the paper and the true ROA."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from certroa.evaluation.plots._style import UNPROVEN, color, figure_and_axes, finish, label, styled

ORDER = ("lqr", "quadratic", "neural", "proposed")


@styled
def plot_case_bars(values: dict, path=None, *, paper: dict | None = None, truth: dict | None = None,
                   statuses: dict | None = None, labels: dict | None = None, paper_labels: dict | None = None,
                   ax=None) -> Figure:
    """Grouped bars; returns the Figure.

    Args:
        values: `{case: {method: mean_pct}}` measured by certroa.
        paper: `{case: {method: mean_pct}}` published numbers (hatched bars next to certroa's); cases without
            published numbers simply have none.
        truth: `{case: mean_pct}` of the true ROA (a dashed line per case).
        statuses: `{case: {method: status}}`; a certificate the verifier did not prove gets no bar but the note
            "not proven" (its set is no region of attraction), a failed method the note "failed".
        labels: legend text per method.  paper_labels: the published column name per method (legend
            "paper: Lipschitz"; default the method's name).
    """
    cases = list(values)
    statuses = statuses or {}
    present = {m for c in cases for m in (*values[c], *statuses.get(c, {}))}
    methods = [m for m in ORDER if m in present] + sorted(present - set(ORDER))
    bars = []  # (values, method, paper?)
    for m in methods:
        bars.append(([values[c].get(m) for c in cases], m, False))
        pv = [(paper or {}).get(c, {}).get(m) for c in cases]
        if any(a is not None for a in pv):
            bars.append((pv, m, True))
    width = 0.8 / max(len(bars), 1)
    fig, ax = figure_and_axes(ax, (max(6.0, 2.4 * len(cases) + 2), 4.2))
    x = np.arange(len(cases))
    for k, (v, m, is_paper) in enumerate(bars):
        pos = x - 0.4 + width * (k + 0.5)
        if is_paper:
            ax.bar(pos, [np.nan if a is None else a for a in v], width, color=color(m), alpha=0.45, hatch="//",
                   edgecolor="k", lw=0.4, label=f"paper: {(paper_labels or {}).get(m) or label(m, None, labels)}")
            continue
        st = [statuses.get(c, {}).get(m) for c in cases]
        shown = [np.nan if a is None or s in UNPROVEN or s == "failed" else a for a, s in zip(v, st, strict=True)]
        b = ax.bar(pos, shown, width, color=color(m), label=f"{label(m, None, labels)} (certroa)")
        ax.bar_label(b, labels=["" if np.isnan(a) else f"{a:.1f}" for a in shown], fontsize=6.5, padding=1)
        for p, s, a in zip(pos, st, v, strict=True):
            note = "not proven" if s in UNPROVEN else "failed" if s == "failed" else None if a is not None else "—"
            if note:
                ax.text(p, 0.5, note, rotation=90, ha="center", va="bottom", fontsize=7, color=color(m))
    if truth:
        ax.hlines([truth.get(c, np.nan) for c in cases], x - 0.42, x + 0.42, colors="k", linestyles="--", lw=1.4,
                  label="true ROA (oracle)")
    ax.set_xticks(x, [c.replace("case", "Case ") for c in cases])
    ax.set(ylabel="ROA size (% of the slice window, mean over slices)", title="ROA size across cases")
    ax.set_ylim(bottom=0)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, ncol=1, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return finish(fig, path)
