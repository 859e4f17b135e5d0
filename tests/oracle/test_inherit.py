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


def test_unstable_trajectories_hand_back_unstable_points(systems):
    s = systems["case1"]
    oracle = SimulationOracle(s)
    X = np.random.default_rng(2).uniform(-1.5, 1.5, size=(30, 2))
    res = oracle.label(X, n_traj=4, n_traj_unstable=5)
    lab = res.labels
    assert 0 < lab.mean() < 1
    counts = np.bincount(res.inherited_from, minlength=30)
    assert np.all(counts[lab == 1] == 4) and np.all(counts[(lab == 0) & (res.reasons == "diverged")] == 5)
    np.testing.assert_array_equal(res.inherited_labels, lab[res.inherited_from])
    # a point of a diverging path diverges too (exact: the tail leaves the ball sooner); of a stable path, converges
    again = oracle.label(res.inherited)
    np.testing.assert_array_equal(again.labels, res.inherited_labels)
    # times lie on the path: after the start, before the verdict, increasing along each trajectory
    assert np.all(res.inherited_t > 0) and np.all(res.inherited_t <= res.t_decide[res.inherited_from] + 1e-9)
    for r in np.unique(res.inherited_from):
        assert np.all(np.diff(res.inherited_t[res.inherited_from == r]) > 0)


def test_points_spread_by_arc_length():
    from certroa.oracle.inherit import arclength_pick

    # a path that crawls: 900 states within 0.01 of the end, 100 covering the unit segment
    P = np.concatenate([np.linspace(0.01, 1, 100), 1 + np.linspace(0, 0.01, 900)])[:, None]
    idx = arclength_pick(np.zeros(1), P, 10)
    gaps = np.diff(np.concatenate([[0.0], P[idx, 0]]))
    assert idx.size == 10 and np.all(np.abs(gaps - 0.101) < 0.02)
    assert arclength_pick(np.zeros(1), P[:3], 10).tolist() == [0, 1, 2]
