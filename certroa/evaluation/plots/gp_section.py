"""Fig. gp: a 1-D cross-section of the GP: mean mu, the band mu +- sigma, the lower confidence bound
mu - beta sigma against the threshold gamma, and the oracle labels along the line."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from certroa.evaluation.plots._style import OKABE_ITO, figure_and_axes, finish, styled


@styled
def plot_gp_section(s, mu, sigma, path=None, *, beta: float = 3.0, gamma: float = 0.9, oracle_labels=None,
                    xlabel: str = "s", data=None, title: str | None = None, ax=None) -> Figure:
    """Draw mu(s), mu +- sigma, LCB = mu - beta sigma and gamma along the line parameter `s` `(p,)`.

    Args:
        s, mu, sigma: `(p,)` arrays along the section.
        oracle_labels: optional `(p,)` 0/1 oracle labels along the line (drawn as a strip).
        data: optional `(s_k, y_k)` training points that lie on the line.
        xlabel: the line parameter's meaning and unit.
    """
    fig, ax = figure_and_axes(ax, (7.5, 4.2))
    blue, red = OKABE_ITO["blue"], OKABE_ITO["vermillion"]
    ax.fill_between(s, mu - sigma, mu + sigma, color=blue, alpha=0.2, label="mu ± sigma")
    ax.plot(s, mu, color=blue, lw=1.8, label="GP mean mu")
    lcb = mu - beta * sigma
    ax.plot(s, lcb, color=red, lw=1.4, ls="--", label=f"LCB mu − {beta:g} sigma")
    ax.axhline(gamma, color="k", lw=0.8, ls=":", label=f"gamma = {gamma:g}")
    ok = lcb >= gamma
    if ok.any():
        ax.fill_between(s, -0.45, -0.3, where=ok, color=OKABE_ITO["green"], step="mid",
                        label="LCB ≥ gamma (pointwise)")
    if oracle_labels is not None:
        lab = np.asarray(oracle_labels) == 1
        ax.fill_between(s, -0.25, -0.1, where=lab, color="0.5", step="mid", label="oracle: stable")
    if data is not None:
        ax.plot(data[0], data[1], "ko", ms=4, ls="none", label="training labels")
    ax.set(xlabel=xlabel, ylabel="stability indicator (1 stable, 0 unstable)", ylim=(-0.5, 1.5),
           xlim=(s[0], s[-1]), title=title or "GP regression of the stability indicator along a line through the SEP")
    ax.legend(loc="upper right", ncol=2, fontsize=7.5)
    return finish(fig, path)
