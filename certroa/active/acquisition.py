"""Frontier acquisition in n-D: a batch of queries where the label is most uncertain beyond the current readout.

Candidates are uniform samples of the whole search box `Omega_sr = [-s, s]^n` (so the frontier is sampled in
proportion to its volume, which is what whole-box coverage weighs).  A candidate counts when the GP predicts it
stable (`mu > level`: 1/2 for the 0/1 label as in the paper's filter of eq. fitness, 0 for the signed target; no
query is spent where instability is already likely) but its LCB is below the readout level
(`mu - beta sigma < gamma`: not yet in the readout, pointwise) and it is not in the verified core (stable by
proof, in the readout already).  Its score is `J = sigma`.

The batch is chosen greedily with the posterior variance updated after each pick as if that query had been
observed (the "kriging believer" / GP-BUCB batch rule, Desautels et al. 2014: the variance does not depend on
the label, so the update is exact for the fantasised point):

    sigma_new^2(x) = sigma^2(x) - c(x, q)^2 / (sigma^2(q) + alpha),    c(x, q) = k(x, q) - (W k_Z(x)) . (W k_Z(q)),

so the next pick avoids the neighbourhood the previous ones will explain, at the GP's own length scales (no
distance parameter), and the oracle labels the whole batch in one call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from certroa.active.posterior import GPPosterior


@dataclass
class Batch:
    """Queries of one round: `queries (k, n)`, `J_queries (k,)` (scores when picked), `max_J` (the largest score
    among the candidates: the stop rule's uncertainty), `n_candidates`."""

    queries: np.ndarray
    J_queries: np.ndarray
    max_J: float
    n_candidates: int


def frontier_batch(post: GPPosterior, k: int, half_width: float, beta: float, gamma: float,
                   rng: np.random.Generator, n_candidates: int = 20_000, keep: int = 4_000,
                   eps: float = 0.0, level: float = 0.5, exclude=None) -> Batch:
    """Up to `k` queries (module docstring).

    Args:
        post: the current posterior.  half_width: `s`.  beta, gamma: the readout level.
        n_candidates: uniform samples of the box drawn this round.
        keep: the best-scoring candidates kept for the greedy batch (bounds memory: `keep x M`).
        eps: picks stop once the best remaining score is below this (the stop rule's `eps_sigma`).
        level: the target's stable/unstable boundary (1/2 for the 0/1 label, 0 for the signed `entry_time`).
        exclude: a Region whose states are never queried (the verified core: they are stable by proof and in
            the readout already).
    """
    n = post.n
    C = rng.uniform(-half_width, half_width, size=(int(n_candidates), n))
    C = C[post.mean(C) > level]
    if exclude is not None and C.shape[0]:
        C = C[~exclude.contains(C)]
    if C.shape[0]:
        mu, sd = post.mean_std(C)
        sel = (mu - beta * sd) < gamma
        C, sd = C[sel], sd[sel]
    if C.shape[0] == 0:
        return Batch(np.zeros((0, n)), np.zeros(0), 0.0, 0)
    order = np.argsort(-sd, kind="stable")[:keep]
    C, var = C[order], sd[order] ** 2
    max_J = float(np.sqrt(var[0]))
    Cs = torch.as_tensor(C / post.lengthscales)
    Ks = torch.exp(torch.cdist(Cs, post._Zs).square().mul_(-0.5)).mul_(post.outputscale)
    V = Ks @ post._W.T  # (c, M): W k_Z(x)
    var_t = torch.as_tensor(var.copy())
    picks, scores = [], []
    for _ in range(int(k)):
        j = int(torch.argmax(var_t))
        if var_t[j] <= max(eps, 0.0) ** 2 or var_t[j] <= 0:
            break
        picks.append(j)
        scores.append(float(var_t[j].sqrt()))
        kq = torch.exp(torch.cdist(Cs, Cs[j:j + 1]).square().mul_(-0.5))[:, 0] * post.outputscale
        cov = kq - V @ V[j]
        var_t = torch.clamp(var_t - cov.square() / (var_t[j] + post.alpha), min=0.0)
        var_t[j] = 0.0
    idx = np.asarray(picks, dtype=int)
    return Batch(C[idx] if idx.size else np.zeros((0, n)), np.asarray(scores), max_J, int(C.shape[0]))
