"""LCB readout: rigorous cells, connectedness to the core, Region save/load."""

import numpy as np
import pytest

import certroa
from certroa.active import GPPosterior, LCBReadout, certify_slice
from certroa.regions import Ball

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
    post = _posterior(with_island=True)
    raster = certify_slice(post, _core(), (0, 1), 1.0, BETA, GAMMA, base=32, depth=3)
    return LCBReadout(post, _core(), [(0, 1)], raster[None], 1.0, BETA, GAMMA, evidence={"queries": 7})


def test_centre_passes_but_cell_bound_fails(readout):
    post = readout.posterior
    # walk out along x1 to the last centre with lcb >= gamma, then back off a little
    xs = np.linspace(0.3, 0.8, 2001)
    line = np.stack([xs, np.zeros_like(xs)], 1)
    ok = post.lcb(line, BETA) >= GAMMA
    c = line[np.argmin(ok) - 5]
    r = 0.02
    assert post.lcb(c[None], BETA)[0] >= GAMMA
    lo, hi = post.cell_bounds(c[None], r, BETA)
    assert lo[0] < GAMMA <= hi[0]
    # the cell really holds states below the level: counting its centre would have been wrong
    ring = c + r * np.stack([np.cos(np.linspace(0, 2 * np.pi, 64)), np.sin(np.linspace(0, 2 * np.pi, 64))], 1)
    assert post.lcb(ring, BETA).min() < GAMMA
    # and the raster excludes the whole cell around that centre
    raster = readout.rasters[0]
    G = raster.shape[0]
    i = int((c[0] + r + 1.0) / 2.0 * G)
    assert not raster[i, G // 2]


def test_readout_inside_certified_level_set_and_connected(readout):
    post, ro = readout.posterior, readout
    island = np.array([[0.9, 0.9]])
    assert post.lcb(island, BETA)[0] >= GAMMA  # pointwise the island clears the level...
    # ...and so does a whole cell around it, at the raster's resolution
    assert post.cell_bounds(island, 2.0 / 256, BETA)[0][0] >= GAMMA
    assert not ro.contains(island)[0]  # ...but it is not connected to the core
    assert ro.contains(np.array([[0.2, 0.1]]))[0]
    g = np.linspace(-1, 1, 301)
    A, B = np.meshgrid(g, g, indexing="ij")
    X = np.stack([A.ravel(), B.ravel()], 1)
    inside = ro.contains(X) & ~_core().contains(X)
    assert inside.sum() > 1000
    assert np.all(post.lcb(X[inside], BETA) >= GAMMA)
    assert np.all(np.linalg.norm(X[inside], axis=1) < 0.8)


def test_radial_rule_off_plane(readout):
    post, ro = readout.posterior, readout
    # an n = 2 readout has every state on its only plane; emulate "off plane" by calling the rule itself
    from certroa.active.readout import certify_points_radial

    X = np.array([[0.2, 0.0], [0.3, 0.3], [0.7, 0.0], [0.95, 0.95]])
    got = certify_points_radial(post, _core(), X, 1.0, BETA, GAMMA)
    np.testing.assert_array_equal(got, [True, True, False, False])
    assert ro.contains(X[:2]).all()


def test_save_load_round_trip(readout, tmp_path, rng):
    ro = readout
    path = ro.save(tmp_path / "readout")
    back = certroa.load_region(path)
    assert isinstance(back, LCBReadout) and back.kind == "probabilistic" and back.status == "estimated"
    assert back.evidence["queries"] == 7
    X = rng.uniform(-1, 1, (3000, 2))
    np.testing.assert_array_equal(back.contains(X), ro.contains(X))
    np.testing.assert_array_equal(back.rasters, ro.rasters)
    assert back.slice_fraction(0, 1.0) == ro.slice_fraction(0, 1.0) > 0
