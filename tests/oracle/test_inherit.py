"""Trajectory inheritance (eq. inherit): points along stable paths are stable, and never queries."""

import numpy as np

from certroa.oracle import SimulationOracle


def test_inherited_points_are_stable(systems, safe_regions):
    s = systems["case2"]
    oracle = SimulationOracle(s)
    X = np.random.default_rng(5).uniform(-0.8, 0.8, size=(40, s.n))
    res = oracle.label(X, safe_region=safe_regions["case2"], n_traj=6)
    stable = np.flatnonzero(res.labels == 1)
    assert stable.size > 5 and res.queries == 40
    assert set(np.unique(res.inherited_from)) == set(stable)
    counts = np.bincount(res.inherited_from, minlength=40)[stable]
    assert np.all(counts == 6)
    assert res.inherited.shape == (6 * stable.size, s.n)
    # the points lie on the way from x0 towards the SEP, not at x0 and not all at the end
    assert not np.any(np.all(np.isclose(res.inherited[:, None, :], X[None]), axis=2))
    again = oracle.label(res.inherited)
    assert np.all(again.labels == 1)
    assert again.queries == len(res.inherited)


def test_no_inheritance_without_request_or_from_unstable(systems):
    s = systems["case2"]
    oracle = SimulationOracle(s)
    X = np.array([[0.0, 0.0, 0.7, 0.0], [0.0, 0.0, 2.0, 0.0]])
    res = oracle.label(X, n_traj=5)
    assert res.labels.tolist() == [0, 0] and res.inherited.shape == (0, 4)
    assert oracle.label(np.array([[0.1, 0, 0, 0]])).inherited.shape == (0, 4)
