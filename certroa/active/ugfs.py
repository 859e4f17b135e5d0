"""Uncertainty-Guided Frontier Search (paper Section III-D).

One round: seed an elite archive, run `iterations` rounds of `N_m` rank-weighted Gaussian probes
(eqs. rankweight, probe, bandwidth), project probes radially into the box `Omega_sr = [-s, s]^n`, keep the
`N_a` best by `J = sigma 1{mu > 1/2}` (eq. fitness), collect every probe with `J >= eps_sigma` into H, and
finally pick `N_b` queries from H in descending J with pairwise distance `>= d_div`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def information(mu: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """`J = sigma * 1{mu > 1/2}` (eq. fitness), `(m,)`."""
    return np.where(mu > 0.5, sigma, 0.0)


def rank_weights(n_archive: int, q: float) -> np.ndarray:
    """Selection probabilities `p_l` of ranks `l = 1..N_a` (eq. rankweight), `(N_a,)` summing to 1."""
    l = np.arange(n_archive, dtype=np.float64)  # l - 1
    qn = q * n_archive
    w = np.exp(-(l**2) / (2 * qn**2)) / (qn * np.sqrt(2 * np.pi))
    return w / w.sum()


def bandwidth(archive: np.ndarray, g: int, xi: float) -> np.ndarray:
    """`b^(g)_d = xi sum_l |x_(l),d - x_(g),d| / (N_a - 1)` (eq. bandwidth), `(n,)`, for archive `(N_a, n)`."""
    return xi * np.abs(archive - archive[g]).sum(axis=0) / (archive.shape[0] - 1)


def project_radial(X: np.ndarray, half_width: float) -> np.ndarray:
    """Radial projection into `[-s, s]^n`: rows with `max|x_d| > s` are scaled by `s / max|x_d|`."""
    scale = np.max(np.abs(X), axis=1) / half_width
    return np.where(scale[:, None] > 1.0, X / np.maximum(scale, 1.0)[:, None], X)


def select_diverse(X: np.ndarray, J: np.ndarray, k: int, d_min: float, avoid: np.ndarray | None = None) -> np.ndarray:
    """Indices of up to `k` rows of `X`, taken in descending J, each `>= d_min` from those already taken
    (and from the rows of `avoid`, e.g. states queried before)."""
    order = np.argsort(-J, kind="stable")
    chosen: list[int] = []
    taken = np.zeros((0, X.shape[1])) if avoid is None else np.asarray(avoid, float)
    for i in order:
        if len(chosen) >= k:
            break
        if taken.shape[0] and np.min(np.linalg.norm(taken - X[i], axis=1)) < d_min:
            continue
        chosen.append(int(i))
        taken = np.vstack([taken, X[i]])
    return np.asarray(chosen, dtype=int)


@dataclass
class SearchResult:
    """Queries picked this round and what the search saw: `queries (k, n)`, `J_queries (k,)`,
    `max_J` (over every probe evaluated), `n_candidates` (= |H|)."""

    queries: np.ndarray
    J_queries: np.ndarray
    max_J: float
    n_candidates: int


def frontier_search(predict, seeds: np.ndarray, half_width: float, settings, rng: np.random.Generator,
                    avoid: np.ndarray | None = None, k: int | None = None) -> SearchResult:
    """One UGFS round.

    Args:
        predict: `(m, n) -> (mu (m,), sigma (m,))`.
        seeds: `(m0, n)` initial states of the archive (projected into the domain first).
        half_width: `s` of `Omega_sr = [-s, s]^n`.
        settings: `ExpansionSettings` (n_archive, n_probes, q, xi, eps_sigma, d_div, iterations, batch).
        avoid: states already queried (the batch keeps `d_div` from them too).
        k: queries to pick (default `settings.batch`).
    """
    st = settings
    k = st.batch if k is None else k
    A = project_radial(np.asarray(seeds, float), half_width)
    JA = information(*predict(A))
    keep = np.argsort(-JA, kind="stable")[: st.n_archive]
    A, JA = A[keep], JA[keep]
    H, JH = [A[JA >= st.eps_sigma]], [JA[JA >= st.eps_sigma]]
    max_J = float(JA.max()) if JA.size else 0.0
    p_full = rank_weights(st.n_archive, st.q)
    for _ in range(st.iterations):
        p = p_full[: len(A)] / p_full[: len(A)].sum()
        guides = rng.choice(len(A), size=st.n_probes, p=p)
        B = np.stack([bandwidth(A, g, st.xi) for g in range(len(A))]) if len(A) > 1 else np.zeros_like(A)
        P = A[guides] + B[guides] * rng.standard_normal((st.n_probes, A.shape[1]))
        P = project_radial(P, half_width)
        JP = information(*predict(P))
        max_J = max(max_J, float(JP.max()))
        hit = JP >= st.eps_sigma
        H.append(P[hit])
        JH.append(JP[hit])
        A2, J2 = np.vstack([A, P]), np.concatenate([JA, JP])
        keep = np.argsort(-J2, kind="stable")[: st.n_archive]
        A, JA = A2[keep], J2[keep]
    H, JH = np.vstack(H), np.concatenate(JH)
    idx = select_diverse(H, JH, k, st.d_div, avoid=avoid)
    Q = H[idx] if idx.size else np.zeros((0, A.shape[1]))
    return SearchResult(Q, JH[idx] if idx.size else np.zeros(0), max_J, int(len(H)))
