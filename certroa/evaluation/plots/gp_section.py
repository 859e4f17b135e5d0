"""Fig. gp: a 1-D cross-section of the GP: mean mu, the band mu +- sigma, the lower confidence bound
mu - beta sigma against the threshold gamma, and the oracle labels along the line."""

from __future__ import annotations

import numpy as np

from certroa.evaluation.plots._style import plt, save


def plot_gp_section(s, mu, sigma, path, beta: float = 3.0, gamma: float = 0.9, labels=None, xlabel: str = "s",
                    data=None):
    """Draw mu(s), mu +- sigma, LCB = mu - beta sigma and gamma along the line parameter `s` `(p,)`.

    Args:
        s, mu, sigma: `(p,)` arrays along the section.
        labels: optional `(p,)` 0/1 oracle labels along the line (drawn as a strip).
        data: optional `(s_k, y_k)` training points that lie on the line.
    """
    fig, ax = plt.subplots(figsize=(7.5, 4.0))
    ax.fill_between(s, mu - sigma, mu + sigma, color="tab:blue", alpha=0.2, label="mu +- sigma")
    ax.plot(s, mu, color="tab:blue", lw=1.8, label="GP mean mu")
    lcb = mu - beta * sigma
    ax.plot(s, lcb, color="tab:red", lw=1.4, ls="--", label=f"LCB mu - {beta:g} sigma")
    ax.axhline(gamma, color="k", lw=0.8, ls=":", label=f"gamma = {gamma:g}")
    ok = lcb >= gamma
    if ok.any():
        ax.fill_between(s, -0.45, -0.3, where=ok, color="tab:green", step="mid", label="LCB >= gamma (pointwise)")
    if labels is not None:
        lab = np.asarray(labels) == 1
        ax.fill_between(s, -0.25, -0.1, where=lab, color="0.5", step="mid", label="oracle: stable")
    if data is not None:
        ax.plot(data[0], data[1], "ko", ms=4, label="training labels")
    ax.set(xlabel=xlabel, ylabel="stability indicator", ylim=(-0.5, 1.5), xlim=(s[0], s[-1]),
           title="GP regression of the stability indicator along a line through the SEP")
    ax.legend(loc="upper right", ncol=2, fontsize=7.5)
    return save(fig, path)
