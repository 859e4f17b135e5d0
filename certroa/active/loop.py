"""The expansion loop (paper Sections III-C, III-D): D_0 -> [fit, search, query, inherit] -> readout.

    D_0 (no oracle call) -> fit GP -> round r = 1, 2, ...:
        search (frontier batch, or UGFS) -> N_b queries (budget permitting) -> oracle labels + inherited points
        -> refit
    until `max J < eps_sigma` for Q_s consecutive rounds (eq. stop) or the query budget is spent.

First-fit guard (a first fit with a huge length scale makes every J tiny): the stop rule only counts after
`min_rounds` rounds with queries; while fewer have run, a UGFS round whose candidate set H is empty queries the
best probes with `J > 0` (`mu > 1/2`) instead.  The length-scale upper bound of the refit is the other half.

`oracle` is anything with `.label(X, safe_region=..., n_traj=...[, n_traj_unstable=...])` returning `labels (m,)`,
`inherited (k, n)`, `inherited_from (k,)` and `queries` (certroa's `SimulationOracle` or `FunctionOracle`);
`n_traj_unstable` is passed only when the settings ask for points of unstable trajectories.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from certroa.active.acquisition import frontier_batch
from certroa.active.dataset import CORE, FAR, INHERITED, QUERY, LabelledData
from certroa.active.initial_data import core_boundary_samples, core_samples, far_field
from certroa.active.readout import LCBReadout
from certroa.active.surrogate import GPSurrogate
from certroa.active.targets import entry_tau, far_exit_times, regression_targets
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
            round), `inherited` (kept this round), `points`, `outputscale`, `lengthscale`, `lengthscales`, `mll`,
            `max_J`, `candidates`, `edge_queries` (this round's queries from the readout's edge, `edge_share`),
            and on measured rounds `roa_percent` (per slice, % of the window), `roa_mean`,
            `box_pct` (% of the window box), else None; `seconds`.
        data: the final training set.  queries: oracle queries spent.  stop_reason: `uncertainty` |
            `budget` | `no_candidates`.  settings: `ExpansionSettings.to_dict()`.  seconds: wall time.
        queried: `(queries, n)` the queried states in order.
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


def build_readout(post, core, system, st: ExpansionSettings, evidence=None) -> LCBReadout:
    """The LCB readout of `post` over `Omega_sr = [-s, s]^n`, `s = domain_scale * w`, grown from `core`."""
    s = st.domain_scale * system.evaluation.window
    return LCBReadout(post, core, s, st.beta, st.gamma, st.readout_max_depth, name=f"{system.name}_lcb_readout",
                      evidence=evidence)


def measure(readout, system, samples: int, seed: int = 0) -> dict:
    """`{"roa_percent": [% of each slice window], "roa_mean", "box_pct"}` on `samples` uniform points per slice
    and of the window box (fixed seeds: every round is measured on the same points)."""
    w, n = system.evaluation.window, system.n
    rng = np.random.default_rng(np.random.SeedSequence([seed, 11]))
    pct = []
    for a, b in system.evaluation.slices:
        X = np.zeros((samples, n))
        X[:, [a, b]] = rng.uniform(-w, w, (samples, 2))
        pct.append(100.0 * float(readout.contains(X).mean()))
    box = 100.0 * float(readout.contains(rng.uniform(-w, w, (samples, n))).mean())
    return {"roa_percent": pct, "roa_mean": float(np.mean(pct)) if pct else None, "box_pct": box}


def _ugfs_round(gp, data, st, s, rng, queried, k, n):
    seeds = np.vstack([rng.uniform(-s, s, size=(st.n_init_probes, n)),
                       data.X[data.y > 0.5][rng.permutation(int((data.y > 0.5).sum()))[:500]]])
    return seeds, frontier_search(gp.predict, seeds, s, st, rng, avoid=queried, k=k)


def _initial_data(system, core, st, rng) -> LabelledData:
    w = system.evaluation.window
    pos = np.vstack([core_samples(core, st.n_core, rng), core_boundary_samples(core, st.n_core_boundary, rng)])
    data = LabelledData(pos, np.ones(len(pos)), np.full(len(pos), CORE))
    data.add(far_field(system.n, st.n_far, st.far_scale * w, rng), np.zeros(st.n_far), FAR)
    return data


def _add_labels(data: LabelledData, st: ExpansionSettings, res, queries: np.ndarray, far_box: float) -> int:
    """Queries with their labels and decision times, then inherited points (each with its trajectory's label and
    the time it still needed) inside the far box; returns how many inherited points were kept."""
    labels = np.asarray(res.labels, float)
    t_dec = np.asarray(getattr(res, "t_decide", np.full(len(labels), np.nan)), float)
    X = np.asarray(res.inherited, float).reshape(-1, data.X.shape[1])
    frm = np.asarray(res.inherited_from, int)
    y = labels[frm] if len(X) else np.zeros(0)
    t_on = getattr(res, "inherited_t", None)
    if st.unstable_time == "far_exit" and t_on is not None:  # unstable paths timed by their far-box exit
        t_dec = far_exit_times(labels, t_dec, X, t_on, frm, far_box)
    data.add(queries, labels, QUERY, t_dec)
    t = t_dec[frm] - np.asarray(t_on, float) if (t_on is not None and len(X)) else np.full(len(X), np.nan)
    inside = np.all(np.abs(X) <= far_box, axis=1)
    X, y, t = X[inside], y[inside], t[inside]
    if st.surrogate == "sparse":
        data.add(X, y, INHERITED, t)
        return len(X)
    kept = data.add_inherited(X, st.thin_radius, y, t)
    data.cap(st.max_points)
    return kept


def _targets(data: LabelledData, st: ExpansionSettings) -> tuple[np.ndarray, float, float]:
    """`(y, tau, tau_u)`: the GP's regression targets and the time scales of their stable and unstable sides
    (`certroa.active.targets`; `tau_u = tau` unless `unstable_scale = "own"`)."""
    tau, tau_u = _taus(data, st)
    return regression_targets(data.y, data.t, st.target, tau, tau_u, st.unstable_floor), tau, tau_u


def _taus(data: LabelledData, st: ExpansionSettings) -> tuple[float, float]:
    """`(tau, tau_u)`: the entry-time target's stable and unstable time scales (`certroa.active.targets`)."""
    q = data.source == QUERY
    tau = entry_tau(data.t[q & (data.y > 0.5)], fallback=entry_tau(data.t[q], 1.0))
    tau_u = entry_tau(data.t[q & (data.y < 0.5)], fallback=tau) if st.unstable_scale == "own" else tau
    return tau, tau_u


def _scales(data: LabelledData, st: ExpansionSettings) -> dict:
    """`{"tau", "tau_unstable"}` of the history row (None for the 0/1 label)."""
    tau, tau_u = _taus(data, st) if st.target == "entry_time" else (None, None)
    return {"tau": tau, "tau_unstable": tau_u}


def expand(system, core, oracle, settings: ExpansionSettings | None = None, progress=None,
           observe=None) -> ExpansionResult:
    """Grow the verified `core` with GP + search + oracle queries.

    Args:
        system: the `System` (window, slices and `n` are taken from it).
        core: verified core `Omega_base` (a proven set of this system: `certroa.regions.trust.require_verified`);
            positives of D_0 are drawn from it, it is passed to the oracle as `safe_region` (early stable exit),
            and the readout contains it.
        oracle: see module docstring.
        settings: `ExpansionSettings` (default: `ExpansionSettings.from_system(system)`).
        progress: optional callable receiving each history row.
        observe: optional callable `observe(row, readout)` on every measured round (benchmarks: truth coverage).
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
    w, n = system.evaluation.window, system.n
    s = st.domain_scale * w
    data = _initial_data(system, core, st, rng)
    gp = GPSurrogate(st.alpha, tuple(b * w for b in st.lengthscale_bounds), st.outputscale_bounds, st.fit_iters,
                     st.fit_lr, ard=st.ard, sparse=st.surrogate == "sparse", inducing=st.inducing,
                     refit_iters=st.refit_iters or None)
    post = gp.fit(data.X, _targets(data, st)[0])
    level = 0.5 if st.target == "label" else 0.0
    history: list[dict] = []
    queried = np.zeros((0, n))
    used, stop_reason = 0, "budget"
    rule = StopRule(st.eps_sigma, st.q_s, st.min_rounds)
    last: dict = {}

    def record(r, labels, kept, search, final=False):
        row = {"round": r, "queries_used": used, "labels": [int(v) for v in labels], "inherited": int(kept),
               "points": len(data), **{k: gp.info[k] for k in ("outputscale", "lengthscale", "lengthscales", "mll")},
               **_scales(data, st),
               "max_J": None if search is None else search.max_J,
               "candidates": None if search is None else search.n_candidates,
               "edge_queries": int(getattr(search, "n_edge", 0)) if search is not None and len(labels) else 0,
               "roa_percent": None, "roa_mean": None, "box_pct": None, "seconds": time.perf_counter() - t0}
        if r % st.history_every == 0 or final:
            last["readout"], last["post"] = build_readout(post, core, system, st), post
            if st.history_samples:
                row.update(measure(last["readout"], system, st.history_samples, st.seed))
            if observe is not None:
                observe(row, last["readout"])
        row["seconds"] = time.perf_counter() - t0
        history.append(row)
        if progress:
            progress(row)

    record(0, [], 0, None)
    r = 0
    while used < st.budget:
        r += 1
        k = min(st.batch, st.budget - used)
        if st.acquisition == "frontier":
            search = frontier_batch(post, k, s, st.beta, st.gamma, rng, st.n_candidates, eps=0.0, level=level,
                                    exclude=core, edge=int(round(st.edge_share * k)), band=st.edge_band)
        else:
            seeds, search = _ugfs_round(gp, data, st, s, rng, queried, k, n)
        if rule.calm_round(search.max_J):
            record(r, [], 0, search)
            if rule.stop:
                stop_reason = "uncertainty"
                break
            continue
        if len(search.queries) == 0 and st.acquisition == "ugfs":  # first-fit guard: best mu > 1/2 probes
            search = frontier_search(gp.predict, seeds, s, replace(st, eps_sigma=1e-12), rng, avoid=queried, k=k)
        if len(search.queries) == 0:
            stop_reason = "no_candidates"
            record(r, [], 0, search)
            break
        kw = {"n_traj_unstable": st.n_traj_unstable} if st.n_traj_unstable else {}
        res = oracle.label(search.queries, safe_region=core, n_traj=st.n_traj, **kw)
        used += int(res.queries)
        rule.queried()
        queried = np.vstack([queried, search.queries])
        kept = _add_labels(data, st, res, search.queries, st.far_scale * w)
        y_fit = _targets(data, st)[0]
        post = gp.fit(data.X, y_fit, first=np.flatnonzero(data.source == QUERY))
        record(r, res.labels, kept, search, final=used >= st.budget)
    evidence = {"method": f"GP LCB readout (eq. final) after {st.acquisition} search", "case": system.name,
                "queries": used,
                "rounds": r, "stop_reason": stop_reason, "preset": st.preset, "hyperparameters": dict(gp.info),
                "settings": st.to_dict()}
    if last.get("post") is post:
        readout = last["readout"]
        readout.evidence.update(evidence)
    else:
        readout = build_readout(post, core, system, st, evidence)
        if st.history_samples:
            history[-1].update(measure(readout, system, st.history_samples, st.seed))
        if observe is not None:
            observe(history[-1], readout)
    return ExpansionResult(readout, history, data, used, stop_reason, st.to_dict(), time.perf_counter() - t0,
                           queried)
