"""ROA size against the number of oracle queries (the expansion's history), with the certificates for reference."""

from __future__ import annotations

from matplotlib.figure import Figure

from certroa.evaluation.plots._style import OKABE_ITO, color, figure_and_axes, finish, label, styled


@styled
def plot_coverage_curve(curves: dict, path=None, *, references: dict | None = None, truth_pct: float | None = None,
                        paper: tuple | None = None, labels: dict | None = None, statuses: dict | None = None,
                        ax=None) -> Figure:
    """Curves of ROA size against queries; returns the Figure.

    Args:
        curves: `{method: (queries (r,), pct (r,))}`, e.g. the expansion history per round.
        references: `{method: pct}` horizontal lines (the certificates, which use no queries).
        truth_pct: the oracle's true ROA size in the same metric (dotted line).
        paper: optional `(queries, pct)` of the paper's published point for the proposed method.
        labels: legend text per method.  statuses: `{method: status}`; unproven references are named so.
    """
    fig, ax = figure_and_axes(ax, (6.6, 4.2))
    statuses = statuses or {}
    for m, (q, v) in curves.items():
        ax.plot(q, v, "-o", ms=3, lw=1.6, color=color(m), label=label(m, None, labels))
    for m, v in (references or {}).items():
        if v is not None:
            ax.axhline(v, color=color(m), ls="--", lw=1.0, label=f"{label(m, statuses.get(m), labels)} (no queries)")
    if truth_pct is not None:
        ax.axhline(truth_pct, color="k", ls=":", lw=1.2, label="true ROA (oracle)")
    if paper is not None:
        ax.plot([paper[0]], [paper[1]], "s", color=OKABE_ITO["vermillion"], ms=7, ls="none",
                label="paper (proposed)")
    ax.set(xlabel="oracle queries (simulations)", ylabel="ROA size (% of the slice window, mean over slices)",
           title="ROA size versus oracle queries")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7.5)
    return finish(fig, path)
