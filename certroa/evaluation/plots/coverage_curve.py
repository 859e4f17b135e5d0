"""ROA size (and, where known, coverage of the true ROA) against the number of oracle queries."""

from __future__ import annotations

from certroa.evaluation.plots._style import color, plt, save


def plot_coverage_curve(curves: dict, path, references: dict | None = None, truth_pct: float | None = None,
                        paper: tuple | None = None):
    """Draw curves and save them.

    Args:
        curves: `{label: (queries (r,), pct (r,))}`, e.g. the expansion history per round.
        references: `{method: pct}` horizontal lines (the certificates, which use no queries).
        truth_pct: the oracle's true ROA size in the same metric (dotted line).
        paper: optional `(queries, pct)` of the paper's published point.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for lab, (q, v) in curves.items():
        ax.plot(q, v, "-o", ms=3, lw=1.6, color=color("proposed") if lab == "proposed" else None, label=lab)
    for method, v in (references or {}).items():
        if v is not None:
            ax.axhline(v, color=color(method), ls="--", lw=1.0, label=f"{method} (no queries)")
    if truth_pct is not None:
        ax.axhline(truth_pct, color="k", ls=":", lw=1.2, label="true ROA (oracle)")
    if paper is not None:
        ax.plot([paper[0]], [paper[1]], "s", color="tab:red", ms=7, label="paper (proposed)")
    ax.set(xlabel="oracle queries", ylabel="ROA size (% of window, mean over slices)",
           title="ROA size versus queries")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=7.5)
    return save(fig, path)
