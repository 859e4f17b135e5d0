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

The readout's edge from inside (`edge > 0`): the frontier rule never queries a state the readout already claims,
so a false claim made by extrapolation (a corner far from every datum whose `mu` rides above its neighbours') is
never corrected by a label.  `edge` of the batch's picks are taken instead among the claimed candidates within
`band` posterior stds of the level,

    mu - beta sigma >= gamma > mu - (beta + band) sigma        (pointwise claimed, one `band` sigma from unclaimed),

by the same greedy variance rule (score `sigma`, shared variance updates, so edge and frontier picks avoid each
other's neighbourhoods).  These are the claims a label can most easily overturn: their LCB margin is small and
their sigma large.  A pool with no candidate left gives its picks to the other one.  `max_J` (the stop rule's
uncertainty) stays the frontier pool's largest score, so the stop rule is the same with or without edge picks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from certroa.active.posterior import GPPosterior


@dataclass
class Batch:
    """Queries of one round: `queries (k, n)`, `J_queries (k,)` (scores when picked), `max_J` (the largest score
    among the frontier candidates: the stop rule's uncertainty), `n_candidates` (frontier candidates), `n_edge`
    (how many of the queries came from the edge pool)."""

    queries: np.ndarray
    J_queries: np.ndarray
    max_J: float
    n_candidates: int
    n_edge: int = 0


def frontier_batch(post: GPPosterior, k: int, half_width: float, beta: float, gamma: float,
                   rng: np.random.Generator, n_candidates: int = 20_000, keep: int = 4_000,
                   eps: float = 0.0, level: float = 0.5, exclude=None, edge: int = 0, band: float = 1.0) -> Batch:
    """Up to `k` queries (module docstring).

    Args:
        post: the current posterior.  half_width: `s`.  beta, gamma: the readout level.
        n_candidates: uniform samples of the box drawn this round.
        keep: the best-scoring candidates kept per pool for the greedy batch (bounds memory: `keep x M`).
        eps: picks stop once the best remaining score is below this (the stop rule's `eps_sigma`).
        level: the target's stable/unstable boundary (1/2 for the 0/1 label, 0 for the signed `entry_time`).
        exclude: a Region whose states are never queried (the verified core: they are stable by proof and in
            the readout already).
        edge: how many of the `k` picks come from the readout's edge from inside (module docstring; 0: none).
        band: the edge pool's width in posterior stds below `mu - beta sigma` (states with
            `gamma <= mu - beta sigma < gamma + band sigma`).
    """
    n = post.n
    C = rng.uniform(-half_width, half_width, size=(int(n_candidates), n))
    C = C[post.mean(C) > level]
    if exclude is not None and C.shape[0]:
        C = C[~exclude.contains(C)]
    mu, sd = post.mean_std(C) if C.shape[0] else (np.zeros(0), np.zeros(0))
    lcb = mu - beta * sd
    out_pool = np.flatnonzero(lcb < gamma)
    edge_pool = np.flatnonzero((lcb >= gamma) & (lcb - band * sd < gamma)) if edge > 0 else np.zeros(0, int)
    out_pool = out_pool[np.argsort(-sd[out_pool], kind="stable")[:keep]]
    edge_pool = edge_pool[np.argsort(-sd[edge_pool], kind="stable")[:keep]]
    if out_pool.size + edge_pool.size == 0:
        return Batch(np.zeros((0, n)), np.zeros(0), 0.0, 0)
    max_J = float(sd[out_pool[0]]) if out_pool.size else 0.0
    sel = np.concatenate([out_pool, edge_pool])
    in_edge = torch.as_tensor(np.arange(sel.size) >= out_pool.size)
    C, var = C[sel], sd[sel] ** 2
    Cs = torch.as_tensor(C / post.lengthscales)
    Ks = torch.exp(torch.cdist(Cs, post._Zs).square().mul_(-0.5)).mul_(post.outputscale)
    V = Ks @ post._W.T  # (c, M): W k_Z(x)
    var_t = torch.as_tensor(var.copy())
    floor = max(eps, 0.0) ** 2
    picks, scores = [], []
    n_edge = min(int(edge), int(k))
    for i in range(int(k)):
        pool = in_edge if i >= int(k) - n_edge else ~in_edge  # frontier picks first, then the edge's
        masked = torch.where(pool, var_t, torch.zeros_like(var_t))
        if masked.max() <= floor or masked.max() <= 0:  # this pool is spent: the other one takes the pick
            masked = torch.where(~pool, var_t, torch.zeros_like(var_t))
        j = int(torch.argmax(masked))
        if masked[j] <= floor or masked[j] <= 0:
            break
        picks.append(j)
        scores.append(float(var_t[j].sqrt()))
        kq = torch.exp(torch.cdist(Cs, Cs[j:j + 1]).square().mul_(-0.5))[:, 0] * post.outputscale
        cov = kq - V @ V[j]
        var_t = torch.clamp(var_t - cov.square() / (var_t[j] + post.alpha), min=0.0)
        var_t[j] = 0.0
    idx = np.asarray(picks, dtype=int)
    return Batch(C[idx] if idx.size else np.zeros((0, n)), np.asarray(scores), max_J, int(out_pool.size),
                 int(np.count_nonzero(idx >= out_pool.size)))
