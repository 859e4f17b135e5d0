"""LCB readout: one membership rule everywhere (segments to the core, rigorous cells), Region save/load."""

import numpy as np
import pytest

import certroa
from certroa.active import GPPosterior, LCBReadout, certify_points_radial, core_exit
from certroa.regions import Ball, Union

BETA, GAMMA = 3.0, 0.9


def _core():
    return Ball(0.1, 2, name="core")  # the readout uses its membership only (trust is the expansion's check)


def _posterior(with_island=False):
    g = np.linspace(-0.5, 0.5, 21)
    A, B = np.meshgrid(g, g, indexing="ij")
    P = np.stack([A.ravel(), B.ravel()], 1)
    P = P[np.linalg.norm(P, axis=1) <= 0.5]
    t = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    N = 0.8 * np.stack([np.cos(t), np.sin(t)], 1)
    X, y = [P, N], [np.ones(len(P)), np.zeros(len(N))]
    if with_island:  # a stable-looking cluster far from the core, separated by negatives
        I = np.array([0.9, 0.9]) + 0.03 * np.stack(np.meshgrid(np.arange(-2, 3), np.arange(-2, 3)), -1).reshape(-1, 2)
        X.append(I)
        y.append(np.ones(len(I)))
    return GPPosterior.from_data(np.vstack(X), np.concatenate(y), 0.5, 0.15, 1e-4)


@pytest.fixture(scope="module")
def readout():
    return LCBReadout(_posterior(with_island=True), _core(), 1.0, BETA, GAMMA, evidence={"queries": 7})


def test_readout_inside_certified_level_set_and_connected(readout):
    post, ro = readout.posterior, readout
    island = np.array([[0.9, 0.9]])
    assert post.lcb(island, BETA)[0] >= GAMMA  # pointwise the island clears the level...
    assert post.cell_bounds(island, 0.01, BETA)[0][0] >= GAMMA  # ...and so does a small cell around it
    assert not ro.contains(island)[0]  # ...but no certified segment joins it to the core
    assert ro.contains(np.array([[0.2, 0.1]]))[0]
    g = np.linspace(-1, 1, 81)
    A, B = np.meshgrid(g, g, indexing="ij")
    X = np.stack([A.ravel(), B.ravel()], 1)
    inside = ro.contains(X) & ~_core().contains(X)
    assert inside.sum() > 100
    # every state of the segment from the core to an accepted state clears the level (dense check)
    t = np.linspace(0.0, 1.0, 200)
    seg = (X[inside][:, None, :] * t[None, :, None]).reshape(-1, 2)
    seg = seg[~_core().contains(seg)]
    assert np.all(post.lcb(seg, BETA) >= GAMMA)
    assert np.all(np.linalg.norm(X[inside], axis=1) < 0.8)


def test_one_rule_on_and_off_a_plane():
    # a 3-D readout: a state on the plane x3 = 0 and one 1e-12 off it get the same answer, for many states
    rng = np.random.default_rng(0)
    P = rng.uniform(-0.5, 0.5, (300, 3))
    P = P[np.linalg.norm(P, axis=1) <= 0.45]
    N = rng.standard_normal((200, 3))
    N = 0.8 * N / np.linalg.norm(N, axis=1, keepdims=True)
    post = GPPosterior.from_data(np.vstack([P, N]), np.r_[np.ones(len(P)), np.zeros(len(N))], 0.5, 0.2, 1e-3)
    ro = LCBReadout(post, Ball(0.1, 3), 1.0, 2.0, 0.6)  # the readout uses the core's membership only
    X = np.zeros((400, 3))
    X[:, :2] = rng.uniform(-0.8, 0.8, (400, 2))
    on = ro.contains(X)
    X[:, 2] = 1e-12
    assert 0 < on.mean() < 1
    np.testing.assert_array_equal(ro.contains(X), on)


def test_core_exit_finds_a_core_point_near_the_boundary():
    core = Union([Ball(0.3, 2), Ball(0.2, 2, center=[0.6, 0.0])], kind="reference", status="estimated")
    X = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, -0.2]])
    t, found = core_exit(core, X)
    assert found.all() and np.all(core.contains(X * t[:, None]))
    # the far member's boundary on the first ray; the third state is in the core with its whole segment
    np.testing.assert_allclose(t, [0.8, 0.3, 1.0], atol=1e-3)


def test_radial_rule_contract(readout):
    post = readout.posterior
    X = np.array([[0.2, 0.0], [0.3, 0.3], [0.7, 0.0], [0.95, 0.95], [1.2, 0.0]])
    got = certify_points_radial(post, _core(), X, 1.0, BETA, GAMMA)
    np.testing.assert_array_equal(got, [True, True, False, False, False])


def test_save_load_round_trip(readout, tmp_path, rng):
    ro = readout
    path = ro.save(tmp_path / "readout")
    back = certroa.load_region(path)
    assert isinstance(back, LCBReadout) and back.kind == "probabilistic" and back.status == "estimated"
    assert back.evidence["queries"] == 7
    X = rng.uniform(-1, 1, (3000, 2))
    np.testing.assert_array_equal(back.contains(X), ro.contains(X))
