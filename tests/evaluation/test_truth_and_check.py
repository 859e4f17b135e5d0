"""Comparison against a (synthetic) ground truth, and the certificate check with an oracle."""

import math

import numpy as np
import pytest

from certroa.errors import ConfigError
from certroa.evaluation import Slice, TruthMap, check_region, compare_box, compare_slice, load_points
from certroa.regions import Ball


class DiscOracle:
    """Stand-in oracle honouring the contract `label(X).labels`: stable iff ||x|| < r."""

    def __init__(self, r):
        self.r, self.calls = r, 0

    def label(self, X):
        self.calls += len(X)
        return type("R", (), {"labels": (np.linalg.norm(X, axis=1) < self.r).astype(np.int8)})()


def truth_map(sl, r, k=201):
    axis = np.linspace(-sl.window, sl.window, k)
    return TruthMap(sl, axis, DiscOracle(r).label(sl.grid(axis)).labels.reshape(k, k))


def test_inner_region_has_no_false_inclusion_and_partial_coverage():
    sl = Slice((0, 2), 3, 1.0)
    t = truth_map(sl, 0.8)
    c = compare_slice(Ball(0.4, 3), t)
    assert c.n_false == 0 and c.false_inclusion_pct == 0.0
    assert c.coverage_pct == pytest.approx(100 * (0.4 / 0.8) ** 2, abs=2.0)
    assert c.truth_pct == pytest.approx(100 * math.pi * 0.64 / 4, abs=1.0)


def test_outer_region_false_inclusion_is_the_annulus():
    sl = Slice((0, 1), 2, 1.0)
    c = compare_slice(Ball(0.9, 2), truth_map(sl, 0.6))
    assert c.coverage_pct == 100.0
    assert c.false_inclusion_pct == pytest.approx(100 * math.pi * (0.81 - 0.36) / 4, abs=1.0)


def test_truth_map_indexing_is_first_coordinate_first():
    sl = Slice((0, 1), 2, 1.0)
    axis = np.array([-0.5, 0.0, 0.5])
    labels = np.zeros((3, 3), np.int8)
    labels[2, 1] = 1  # x1 = 0.5, x2 = 0
    t = TruthMap(sl, axis, labels)
    idx = np.flatnonzero(labels.ravel())
    assert np.allclose(t.points[idx], [[0.5, 0.0]])
    with pytest.raises(ConfigError, match="labels must be"):
        TruthMap(sl, axis, np.zeros((3, 2)))


def test_truth_map_npz_round_trip(tmp_path):
    sl = Slice((0, 1), 2, 1.0)
    t = truth_map(sl, 0.5, k=21)
    np.savez(tmp_path / "map.npz", labels=t.labels, axis=t.axis, settings=np.array('{"rho_max": 5.0}'))
    back = TruthMap.from_npz(tmp_path / "map.npz", sl)
    assert np.array_equal(back.labels, t.labels) and back.settings == {"rho_max": 5.0}


def test_box_comparison():
    X = np.random.default_rng(0).uniform(-1, 1, (20_000, 3))
    labels = DiscOracle(0.5).label(X).labels
    c = compare_box(Ball(0.6, 3), X, labels)
    exact = 100 * (4 / 3) * math.pi * (0.6**3 - 0.5**3) / 8
    assert c.false_inclusion_pct == pytest.approx(exact, abs=0.5)


def test_check_region_simulates_only_claimed_states():
    X = np.array([[0.1, 0.0], [0.55, 0.0], [0.9, 0.0]])
    oracle = DiscOracle(0.5)
    res = check_region(Ball(0.6, 2), X, oracle=oracle)
    assert res.claimed.tolist() == [True, True, False]
    assert res.labels.tolist() == [1, 0, -1]
    assert res.claimed_unstable.tolist() == [False, True, False]
    assert oracle.calls == 2 and res.queries == 2
    assert res.summary() == {"states": 3, "claimed": 2, "queries": 2, "claimed_stable": 1, "claimed_unstable": 1}
    assert check_region(Ball(0.6, 2), X).labels is None


def test_load_points_formats(tmp_path):
    X = np.array([[0.1, -0.2], [0.3, 0.4]])
    (tmp_path / "p.csv").write_text("x1,x2\n0.1,-0.2\n0.3,0.4\n")
    np.savetxt(tmp_path / "p.txt", X)
    np.save(tmp_path / "p.npy", X)
    np.savez(tmp_path / "p.npz", X=X)
    for name in ("p.csv", "p.txt", "p.npy", "p.npz"):
        assert np.allclose(load_points(tmp_path / name, 2), X)
    with pytest.raises(ConfigError, match="expected an"):
        load_points(tmp_path / "p.csv", 3)
    with pytest.raises(ConfigError, match="does not exist"):
        load_points(tmp_path / "missing.csv")
