"""The expansion loop (paper Sections III-C, III-D): D_0 -> [fit, UGFS, query, inherit] -> readout.

    D_0 (no oracle call) -> fit GP -> round r = 1, 2, ...:
        UGFS search -> N_b queries (budget permitting) -> oracle labels + inherited points -> refit
    until `max J < eps_sigma` for Q_s consecutive rounds (eq. stop) or the query budget is spent.

First-fit guard (a first fit with a huge length scale makes every J tiny): the stop rule only counts after
`min_rounds` rounds with queries; while fewer have run, a round whose candidate set H is empty queries the best
probes with `J > 0` (`mu > 1/2`) instead.  The length-scale upper bound of the refit is the other half of the guard.

`oracle` is anything with `.label(X, safe_region=..., n_traj=...)` returning `labels (m,)`,
`inherited (k, n)` and `queries` (certroa's `SimulationOracle` or `FunctionOracle`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from certroa.active.dataset import CORE, FAR, QUERY, LabelledData
from certroa.active.initial_data import core_samples, far_field
from certroa.active.readout import LCBReadout, certify_slice
from certroa.active.surrogate import GPSurrogate
from certroa.active.ugfs import frontier_search
from certroa.errors import ConfigError, VerificationError
from certroa.regions.trust import require_verified
from certroa.settings import ExpansionSettings


@dataclass
class ExpansionResult:
    """Outcome of `expand`.

    Attributes:
        readout: the final `LCBReadout` (kind `probabilistic`, status `estimated`).
        history: one dict per round (round 0 = D_0 only): `queries_used` (cumulative), `labels` (this
            round), `inherited` (kept this round), `points`, `outputscale`, `lengthscale`, `mll`, `max_J`,
            `candidates`, `roa_percent` (per slice, % of the window), `roa_mean`, `seconds`.
        data: the final training set.  queries: oracle queries spent.  stop_reason: `uncertainty` |
            `budget` | `no_candidates`.  settings: `ExpansionSettings.to_dict()`.  seconds: wall time.
    """

    readout: LCBReadout
    history: list[dict]
    data: LabelledData
    queries: int
    stop_reason: str
    settings: dict
    seconds: float
    queried: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))


class StopRule:
    """Eq. (stop) with the first-fit guard: stop once `max J < eps_sigma` held for `q_s` consecutive rounds,
    counting only rounds after `min_rounds` rounds with queries; a round with `max J >= eps_sigma` resets."""

    def __init__(self, eps_sigma: float, q_s: int, min_rounds: int):
        self.eps, self.q_s, self.min_rounds = eps_sigma, q_s, min_rounds
        self.calm, self.query_rounds = 0, 0

    def armed(self) -> bool:
        return self.query_rounds >= self.min_rounds

    def calm_round(self, max_J: float) -> bool:
        """True when this round's search counts toward the stop (no queries are made in it)."""
        if max_J < self.eps and self.armed():
            self.calm += 1
            return True
        self.calm = 0
        return False

    def queried(self) -> None:
        self.query_rounds += 1

    @property
    def stop(self) -> bool:
        return self.calm >= self.q_s


def build_readout(post, core, system, st: ExpansionSettings, base: int, depth: int, evidence=None) -> LCBReadout:
    s = st.domain_scale * system.evaluation.window
    pairs = list(system.evaluation.slices)
    rasters = [certify_slice(post, core, p, s, st.beta, st.gamma, base, depth) for p in pairs]
    return LCBReadout(post, core, pairs, np.stack(rasters), s, st.beta, st.gamma, st.readout_max_depth,
                      name=f"{system.name}_lcb_readout", evidence=evidence)


def _probe_seeds(system, st: ExpansionSettings, s: float, rng) -> np.ndarray:
    """`(n_init_probes, n)` seeds of the UGFS archive: uniform in `[-s, s]^n`, a fraction `slice_probes` of them
    uniform on the evaluation slice planes (other coordinates 0)."""
    X = rng.uniform(-s, s, size=(st.n_init_probes, system.n))
    k = int(round(st.slice_probes * st.n_init_probes))
    pairs = list(system.evaluation.slices)
    if k and pairs and system.n > 2:  # in 2-D the one slice is the whole box: nothing to do
        which = rng.integers(0, len(pairs), k)
        P = np.zeros((k, system.n))
        for j, (a, b) in enumerate(pairs):
            rows = which == j
            P[rows, a], P[rows, b] = X[:k][rows, a], X[:k][rows, b]
        X[:k] = P
    return X


def _roa_percent(readout: LCBReadout, window: float) -> list[float]:
    return [100.0 * readout.slice_fraction(k, window) for k in range(len(readout.pairs))]


def expand(system, core, oracle, settings: ExpansionSettings | None = None, progress=None) -> ExpansionResult:
    """Grow the verified `core` (a Region of kind `verified`) with GP + UGFS + oracle queries.

    Args:
        system: the `System` (window, slices and `n` are taken from it).
        core: verified core `Omega_base` (a proven set of this system: `certroa.regions.trust.require_verified`);
            positives of D_0 are drawn from it, and it is passed to the oracle as `safe_region` (early stable exit).
        oracle: see module docstring.
        settings: `ExpansionSettings` (default: `ExpansionSettings.from_system(system)`).
        progress: optional callable receiving each history row.
    """
    st = settings or ExpansionSettings.from_system(system)
    if core.n != system.n:
        raise ConfigError(f"core lives in R^{core.n}, system in R^{system.n}")
    try:  # the core is the oracle's safe region and the readout's anchor: a proven set of this system
        require_verified(core, system, role="the expansion's core")
    except VerificationError as exc:
        raise ConfigError(str(exc)) from None
    t0 = time.perf_counter()
    torch.manual_seed(st.seed)
    rng = np.random.default_rng(st.seed)
    w = system.evaluation.window
    s = st.domain_scale * w
    pos = core_samples(core, st.n_core, rng)
    data = LabelledData(pos, np.ones(len(pos)), np.full(len(pos), CORE))
    data.add(far_field(system.n, st.n_far, st.far_scale * w, rng), np.zeros(st.n_far), FAR)
    gp = GPSurrogate(st.alpha, st.lengthscale_bounds, st.outputscale_bounds, st.fit_iters, st.fit_lr)
    post = gp.fit(data.X, data.y)
    history: list[dict] = []
    queried = np.zeros((0, system.n))
    used, stop_reason = 0, "budget"
    rule = StopRule(st.eps_sigma, st.q_s, st.min_rounds)

    last = {}  # the readout of the latest history row that has one, with the posterior it was built from

    def record(r, labels, kept, search):
        roa = None
        if r % st.history_every == 0:
            last["readout"], last["post"] = build_readout(post, core, system, st, st.readout_base,
                                                          st.readout_depth), post
            roa = _roa_percent(last["readout"], w)
        row = {"round": r, "queries_used": used, "labels": [int(v) for v in labels], "inherited": int(kept),
               "points": len(data), **{k: gp.info[k] for k in ("outputscale", "lengthscale", "mll")},
               "max_J": None if search is None else search.max_J,
               "candidates": None if search is None else search.n_candidates,
               "roa_percent": roa, "roa_mean": None if roa is None else float(np.mean(roa)),
               "seconds": time.perf_counter() - t0}
        history.append(row)
        if progress:
            progress(row)

    record(0, [], 0, None)
    r = 0
    while used < st.budget:
        r += 1
        seeds = np.vstack([_probe_seeds(system, st, s, rng),
                           data.X[data.y > 0.5][rng.permutation(int((data.y > 0.5).sum()))[:500]]])
        k = min(st.batch, st.budget - used)
        search = frontier_search(gp.predict, seeds, s, st, rng, avoid=queried, k=k)
        if rule.calm_round(search.max_J):
            record(r, [], 0, search)
            if rule.stop:
                stop_reason = "uncertainty"
                break
            continue
        if len(search.queries) == 0:  # first-fit guard: query the best mu > 1/2 probes anyway
            search = frontier_search(gp.predict, seeds, s, replace(st, eps_sigma=1e-12), rng, avoid=queried, k=k)
        if len(search.queries) == 0:
            stop_reason = "no_candidates"
            record(r, [], 0, search)
            break
        res = oracle.label(search.queries, safe_region=core, n_traj=st.n_traj)
        used += int(res.queries)
        rule.queried()
        queried = np.vstack([queried, search.queries])
        data.add(search.queries, np.asarray(res.labels, float), QUERY)
        kept = data.add_inherited(res.inherited, st.thin_radius)
        data.cap(st.max_points)
        post = gp.fit(data.X, data.y)
        record(r, res.labels, kept, search)
    evidence = {"method": "GP LCB readout (eq. final) after UGFS", "queries": used, "rounds": r,
                "stop_reason": stop_reason, "hyperparameters": dict(gp.info), "settings": st.to_dict()}
    if last.get("post") is post:
        readout = last["readout"]
        readout.evidence.update(evidence)
    else:
        readout = build_readout(post, core, system, st, st.readout_base, st.readout_depth, evidence)
        history[-1]["roa_percent"] = _roa_percent(readout, w)
        history[-1]["roa_mean"] = float(np.mean(history[-1]["roa_percent"]))
    return ExpansionResult(readout, history, data, used, stop_reason, st.to_dict(), time.perf_counter() - t0,
                           queried)
