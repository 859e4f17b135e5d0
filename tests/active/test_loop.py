"""Expansion loop: query accounting, stop rule, first-fit guard, seed reproducibility, soundness vs truth."""

from types import SimpleNamespace

import numpy as np
import pytest

import certroa
from certroa.active import ExpansionSettings, expand
from certroa.active.loop import StopRule
from certroa.regions import Ball
from certroa.testing import assume_verified

RADIUS = 0.6  # the fake oracle's true ROA: the disk ||x|| < 0.6


def _decide_time(X):
    """A time to decide that grows like `ln(1 / d)` at distance d from the boundary (a real trajectory lingers
    there, `certroa.active.targets`)."""
    d = np.abs(np.linalg.norm(X, axis=1) - RADIUS)
    return 0.1 + np.log(RADIUS / np.maximum(d, 1e-9))


class DiskOracle:
    """Labels by a known analytic set; a stable state inherits `n_traj` points on its segment to the SEP, an
    unstable one `n_traj_unstable` on its ray outwards; decision times as `_decide_time`."""

    def __init__(self):
        self.calls = 0

    def label(self, X, safe_region=None, n_traj=0, n_traj_unstable=0):
        self.calls += 1
        X = np.asarray(X, float)
        labels = (np.linalg.norm(X, axis=1) < RADIUS).astype(np.int8)
        t = np.linspace(0.05, 0.95, n_traj) if n_traj else np.zeros(0)
        stable = np.flatnonzero(labels == 1)
        inherited = (X[stable, None, :] * t[None, :, None]).reshape(-1, X.shape[1])
        frm = np.repeat(stable, len(t))
        if n_traj_unstable:  # unstable states move outwards along their ray
            u = np.linspace(1.05, 1.5, n_traj_unstable)
            bad = np.flatnonzero(labels == 0)
            inherited = np.vstack([inherited, (X[bad, None, :] * u[None, :, None]).reshape(-1, X.shape[1])])
            frm = np.concatenate([frm, np.repeat(bad, len(u))])
        t_dec = _decide_time(X)
        t_on = t_dec[frm] - _decide_time(inherited) if len(inherited) else np.zeros(0)
        return SimpleNamespace(labels=labels, inherited=inherited, inherited_from=frm, queries=len(X),
                               t_decide=t_dec, inherited_t=t_on)


def _settings(paper=False, **kw):
    base = dict(budget=15, batch=5, iterations=6, n_init_probes=300, n_candidates=3000, n_core=20, n_core_boundary=20,
                n_far=16, n_traj=10, fit_iters=25, inducing=200, history_samples=300, seed=7)
    base.update(kw)
    return ExpansionSettings.paper(**base) if paper else ExpansionSettings(**base)


def _system():
    return certroa.load_case("case1")  # only its window (1.0) and slice list are used with the fake oracle


def _core():
    # inside the fake oracle's disk by construction; labelled verified for Case I by the test's own argument
    return assume_verified(Ball(0.15, 2, name="core"), _system(), "inside the fake oracle's disk ||x|| < 0.6")


def test_stop_rule_counts_consecutive_calm_rounds_after_guard():
    rule = StopRule(eps_sigma=0.05, q_s=2, min_rounds=1)
    assert not rule.calm_round(0.01)  # before any query round: the first-fit guard ignores it
    rule.queried()
    assert rule.calm_round(0.01) and not rule.stop
    assert not rule.calm_round(0.2)  # an informative round resets the count
    rule.queried()
    assert rule.calm_round(0.04) and not rule.stop
    assert rule.calm_round(0.0) and rule.stop


@pytest.mark.parametrize("paper", [False, True])
def test_loop_accounts_queries_and_stays_inside_truth(paper):
    oracle = DiskOracle()
    res = expand(_system(), _core(), oracle, _settings(paper))
    h = res.history
    assert res.queries == h[-1]["queries_used"] == sum(len(r["labels"]) for r in h) <= 15
    assert h[0]["queries_used"] == 0 and h[0]["labels"] == []  # D_0 costs no oracle call
    assert all(r["roa_percent"] is not None and r["box_pct"] is not None for r in h)
    for key in ("outputscale", "lengthscale", "max_J", "inherited", "points", "candidates"):
        assert key in h[-1]
    assert res.readout.evidence["preset"] == ("paper" if paper else "default")
    X = np.random.default_rng(0).uniform(-1, 1, (20000, 2))
    inside = res.readout.contains(X)
    assert inside.mean() > 0.03  # it did expand beyond the core (area 0.15^2 pi / 4 = 1.8% of the window)
    # the readout is a bound of the GP, not a proof: after 15 queries a few states next to the boundary may be read
    # out (default: 0.28 % of the window, 0.016 w beyond it; paper preset: none); a wrong sign or scale of the
    # targets or of sigma would claim far more (the audit, not this test, states the guarantee)
    r = np.linalg.norm(X, axis=1)
    assert np.mean(inside & (r >= RADIUS)) < 0.005
    assert r[inside].max() < RADIUS + 0.05


def test_first_fit_guard_queries_before_stopping():
    # a length scale forced huge makes every sigma tiny from the first fit on: without the guard the
    # stop rule would fire before any query
    st = _settings(paper=True, lengthscale_bounds=(3.0, 5.0), outputscale_bounds=(0.05, 0.06), q_s=1)
    unguarded = expand(_system(), _core(), DiskOracle(), ExpansionSettings(**{**st.to_dict(), "min_rounds": 0,
                       "lengthscale_bounds": (3.0, 5.0), "outputscale_bounds": (0.05, 0.06)}))
    assert unguarded.queries == 0 and unguarded.stop_reason == "uncertainty"  # the pitfall itself
    res = expand(_system(), _core(), DiskOracle(), st)
    assert res.queries > 0
    assert res.stop_reason == "uncertainty"
    assert max(r["max_J"] for r in res.history[1:]) < st.eps_sigma


def test_same_seed_same_history():
    a = expand(_system(), _core(), DiskOracle(), _settings(budget=10))
    b = expand(_system(), _core(), DiskOracle(), _settings(budget=10))
    def strip(h):
        return [{k: v for k, v in r.items() if k != "seconds"} for r in h]

    assert strip(a.history) == strip(b.history)
    np.testing.assert_array_equal(a.queried, b.queried)
    c = expand(_system(), _core(), DiskOracle(), _settings(budget=10, seed=8))
    assert not np.array_equal(a.queried, c.queried)


def test_edge_share_queries_claimed_states_and_records_them():
    # edge_share 0.4 of a batch of 5: 2 picks per round at the readout's edge from inside (when it has any)
    res = expand(_system(), _core(), DiskOracle(), _settings(edge_share=0.4))
    edge = [r["edge_queries"] for r in res.history]
    assert edge[0] == 0 and sum(edge) > 0 and all(e <= 2 for e in edge)
    assert sum(r["edge_queries"] for r in expand(_system(), _core(), DiskOracle(), _settings()).history) == 0


def test_history_every_changes_only_which_rounds_are_measured():
    """The per-round measuring is a record: measuring every third round gives the same queries and readout."""
    every = expand(_system(), _core(), DiskOracle(), _settings(budget=20, history_every=1))
    sparse = expand(_system(), _core(), DiskOracle(), _settings(budget=20, history_every=3))
    np.testing.assert_array_equal(every.queried, sparse.queried)
    X = np.random.default_rng(3).uniform(-1, 1, (400, 2))
    np.testing.assert_array_equal(every.readout.contains(X), sparse.readout.contains(X))
    measured = [h["round"] for h in sparse.history if h["box_pct"] is not None]
    assert measured == [r for r in range(len(sparse.history)) if r % 3 == 0 or r == len(sparse.history) - 1]
    last = sparse.history[-1]
    assert last["box_pct"] == every.history[-1]["box_pct"]  # the final round is always measured
