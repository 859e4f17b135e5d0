"""Optimised quadratic baseline (cvxpy + clarabel): choose P to enlarge `{x^T P x <= 1}`, then verify.

Proposing is not proving: the SDP below only *proposes* P from samples; the level is then proven by the
verifier (`certify.certify_quadratic`).  Round k, from a P_k normalised so that its sampled decrease
level is 1 (`sampled_level`):

    minimise   trace(P)                                       (enlarges every axis of the ellipsoid)
    s.t.       2 x^T P f(x) <= -eps ||x||^2   for samples x in {x^T P_k x <= growth} with Vdot_k(x) < 0,
               x^T P x >= 1                     for the samples there where Vdot_k(x) >= 0 (kept outside),
               P >= P_k / growth,   P >= I / window^2,   A^T P + P A <= -q_keep Q_0,

all linear in P.  The first constraint family keeps the proposal decreasing where P_k decreases; the second
keeps the new ellipsoid away from states where decrease failed; `P >= I / window^2` stops growth beyond the
evaluation window (nothing is gained there); `Q_0 = -(A^T P_0 + P_0 A)` keeps a decrease rate at the SEP that the
verifier can prove (without it the SDP drives the local rate to zero and the proof fails next to the SEP).
Every random step takes `seed`.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from certroa.errors import ConfigError


def ellipsoid_samples(P: np.ndarray, c: float, m: int, rng) -> np.ndarray:
    """`(m, n)` uniform samples of `{x^T P x <= c}`."""
    n = P.shape[0]
    u = rng.standard_normal((m, n))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    u *= rng.uniform(0, 1, (m, 1)) ** (1.0 / n)
    L = np.linalg.cholesky(P / c)
    return np.linalg.solve(L.T, u.T).T


def sampled_level(system, P: np.ndarray, c_max: float, m: int, rng, exclude_radius: float = 0.0) -> float:
    """Sampled (not proven) largest c with `Vdot < 0` on the samples of `{V <= c}`: `min V` over failing samples."""
    c = float(c_max)
    for _ in range(6):  # zoom: resample inside twice the level found so far
        X = ellipsoid_samples(P, c, m, rng)
        g = 2.0 * np.einsum("mi,ij,mj->m", X, P, system.f(X))
        V = np.einsum("mi,ij,mj->m", X, P, X)
        bad = (g >= 0) & (np.linalg.norm(X, axis=1) > exclude_radius)
        if not np.any(bad):
            return c
        c = min(c, 2.0 * float(V[bad].min()))
    return c / 2.0


def optimise_quadratic(system, P0: np.ndarray, *, rounds: int = 8, growth: float = 1.5, samples: int = 8000,
                       eps: float = 1e-4, q_keep: float = 0.5, seed: int = 0,
                       window: float | None = None) -> tuple[np.ndarray, list]:
    """Propose a P (module docstring) starting from `P0`; returns `(P, history)` (P normalised to level 1).

    Args:
        rounds: SDP rounds; growth: how far beyond the current ellipsoid samples are drawn;
        samples: samples per round; eps: decrease margin on samples; seed: RNG seed;
        q_keep: the linear decrease kept from P0, `A^T P + P A <= -q_keep Q0` (a verifiable margin at the SEP);
        window: half-width beyond which the ellipsoid is not grown (default `system.evaluation.window`).
    """
    import cvxpy as cp

    if rounds < 1 or growth <= 1 or samples < 10:
        raise ConfigError("optimise_quadratic: rounds >= 1, growth > 1, samples >= 10")
    rng = np.random.default_rng(seed)
    n, A = system.n, system.A
    w = system.evaluation.window if window is None else float(window)
    P = np.asarray(P0, float)
    r_sep = 1e-3 * w
    P = P / sampled_level(system, P, np.max(np.linalg.eigvalsh(P)) * w * w, 20 * samples, rng, r_sep)
    Q0 = -(A.T @ P + P @ A)
    Q0 = 0.5 * (Q0 + Q0.T)
    if np.linalg.eigvalsh(Q0)[0] <= 0:
        raise ConfigError("optimise_quadratic: P0 must satisfy A^T P0 + P0 A < 0 (start from lqr_matrix)")
    history = []
    best, g = P, growth
    for k in range(rounds):
        P = best
        t0 = time.perf_counter()
        X = ellipsoid_samples(P, g, samples, rng)
        X = X[np.linalg.norm(X, axis=1) > r_sep]
        F = system.f(X)
        good = np.einsum("mi,ij,mj->m", X, P, F) < 0
        S = cp.Variable((n, n), symmetric=True)
        G = np.einsum("mi,mj->mij", X[good], F[good])  # 2 x^T S f = 2 <S, sym(x f^T)>
        G = 0.5 * (G + G.transpose(0, 2, 1)).reshape(-1, n * n)
        H = np.einsum("mi,mj->mij", X[~good], X[~good]).reshape(-1, n * n)
        s = cp.vec(S, order="C")
        cons = [2 * (G @ s) <= -eps * np.sum(X[good] ** 2, 1), S >> P / g, S >> np.eye(n) / w**2,
                A.T @ S + S @ A << -q_keep * Q0]
        if H.shape[0]:
            cons.append(H @ s >= 1.0)
        prob = cp.Problem(cp.Minimize(cp.trace(S)), cons)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "solution may be inaccurate": handled below
            prob.solve(solver=cp.CLARABEL)
        # an inaccurate solve is still a usable *proposal*: the verifier decides what it is worth
        Pn = None if S.value is None else 0.5 * (S.value + S.value.T)
        if prob.status not in ("optimal", "optimal_inaccurate") or Pn is None or np.linalg.eigvalsh(Pn)[0] <= 0:
            g = 1 + 0.5 * (g - 1)
            history.append({"round": k, "status": prob.status, "accepted": False, "growth": g})
            continue
        lev = sampled_level(system, Pn, growth * 2, 20 * samples, rng, r_sep)
        accepted = np.trace(Pn / lev) < np.trace(best)  # keep only proposals that really grow the set
        if accepted:
            best = Pn / lev
        else:
            g = 1 + 0.5 * (g - 1)  # the samples missed a failure: grow more cautiously
        history.append({"round": k, "status": prob.status, "trace": float(np.trace(Pn / lev)), "sampled_level": lev,
                        "accepted": bool(accepted), "growth": g, "good": int(good.sum()), "bad": int((~good).sum()),
                        "time_s": time.perf_counter() - t0})
    return best, history
