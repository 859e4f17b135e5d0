"""Expansion loop: query accounting, stop rule, first-fit guard, seed reproducibility, soundness vs truth."""

from types import SimpleNamespace

import numpy as np

import certroa
from certroa.active import ExpansionSettings, expand
from certroa.active.loop import StopRule
from certroa.regions import Ball
from certroa.testing import assume_verified

RADIUS = 0.6  # the fake oracle's true ROA: the disk ||x|| < 0.6


class DiskOracle:
    """Labels by a known analytic set; a stable state inherits `n_traj` points on its segment to the SEP."""

    def __init__(self):
        self.calls = 0

    def label(self, X, safe_region=None, n_traj=0):
        self.calls += 1
        X = np.asarray(X, float)
        labels = (np.linalg.norm(X, axis=1) < RADIUS).astype(np.int8)
        t = np.linspace(0.05, 0.95, n_traj) if n_traj else np.zeros(0)
        stable = np.flatnonzero(labels == 1)
        inherited = (X[stable, None, :] * t[None, :, None]).reshape(-1, X.shape[1])
        return SimpleNamespace(labels=labels, inherited=inherited, inherited_from=np.repeat(stable, len(t)),
                               queries=len(X))


def _settings(**kw):
    base = dict(budget=15, batch=5, iterations=6, n_init_probes=300, n_core=20, n_far=16, n_traj=10,
                fit_iters=25, readout_base=16, readout_depth=3, seed=7)
    base.update(kw)
    return ExpansionSettings(**base)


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


def test_loop_accounts_queries_and_stays_inside_truth():
    oracle = DiskOracle()
    res = expand(_system(), _core(), oracle, _settings())
    h = res.history
    assert res.queries == h[-1]["queries_used"] == sum(len(r["labels"]) for r in h) <= 15
    assert h[0]["queries_used"] == 0 and h[0]["labels"] == []  # D_0 costs no oracle call
    assert all(r["roa_percent"] is not None for r in h)
    for key in ("outputscale", "lengthscale", "max_J", "inherited", "points", "candidates"):
        assert key in h[-1]
    X = np.random.default_rng(0).uniform(-1, 1, (20000, 2))
    inside = res.readout.contains(X)
    assert inside.mean() > 0.03  # it did expand beyond the core (area 0.15^2 pi / 4 = 1.8% of the window)
    assert np.all(np.linalg.norm(X[inside], axis=1) < RADIUS)  # no false inclusion


def test_first_fit_guard_queries_before_stopping():
    # a length scale forced huge makes every sigma tiny from the first fit on: without the guard the
    # stop rule would fire before any query
    st = _settings(lengthscale_bounds=(3.0, 5.0), outputscale_bounds=(0.05, 0.06), q_s=1)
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
