"""Region contract: contains() shapes, closed status set, save/load round trips."""

import numpy as np
import pytest

import certroa
from certroa.errors import ConfigError, RegionFileError
from certroa.regions import Ball, Box, QuadraticSublevel, Union


def test_round_trip_keeps_membership_and_provenance(tmp_path, rng):
    P = np.array([[2.0, 0.3], [0.3, 1.0]])
    q = QuadraticSublevel(P, 0.4, name="q", evidence={"level": 0.4, "cells": np.arange(3)})
    u = Union([q, Ball(0.2, 2, center=[0.5, 0.0], name="b")], name="both")
    X = rng.uniform(-1, 1, (2000, 2))
    for r in (q, u, Box([-0.1, -0.2], [0.3, 0.4], name="box")):
        back = certroa.load_region(r.save(tmp_path / r.name))
        assert type(back) is type(r) and back.name == r.name and back.kind == r.kind
        assert np.array_equal(back.contains(X), r.contains(X))
    assert certroa.load_region(tmp_path / "q.npz").evidence["cells"] == [0, 1, 2]


def test_union_is_the_or_of_members(rng):
    a, b = Ball(0.3, 2), Ball(0.3, 2, center=[0.4, 0])
    X = rng.uniform(-1, 1, (500, 2))
    assert np.array_equal(Union([a, b]).contains(X), a.contains(X) | b.contains(X))


def test_verified_kind_requires_verified_status():
    with pytest.raises(ConfigError, match="verified"):
        Ball(0.1, 2, kind="verified", status="inconclusive")
    with pytest.raises(ConfigError, match="status"):
        Ball(0.1, 2, status="probably")


def test_contains_checks_dimension():
    with pytest.raises(ConfigError, match=r"R\^2"):
        Ball(0.1, 2).contains(np.zeros((3, 4)))


def test_loading_garbage_is_a_region_file_error(tmp_path):
    p = tmp_path / "bad.npz"
    p.write_bytes(b"not a zip")
    with pytest.raises(RegionFileError):
        certroa.load_region(p)


@pytest.mark.parametrize("region", [
    Ball(0.3, 2, center=[0.1, -0.2]),
    Box([-0.1, -0.2], [0.3, 0.4]),
    QuadraticSublevel(np.array([[2.0, 0.9], [0.9, 1.0]]), 0.4),
    Union([Ball(0.2, 2, center=[0.5, 0.0]), QuadraticSublevel(np.eye(2), 0.01)]),
], ids=["ball", "box", "ellipse", "union"])
def test_bounding_box_contains_the_region_and_touches_it(region, rng):
    lo, hi = region.bounding_box()
    X = rng.uniform(-2, 2, (400_000, 2))
    inside = X[region.contains(X)]
    assert np.all(inside >= lo) and np.all(inside <= hi)
    # tight: the sampled extent reaches the box on every side (within the sampling resolution)
    assert np.all(inside.min(0) - lo < 0.02) and np.all(hi - inside.max(0) < 0.02)


def test_bounding_box_is_optional():
    class Halfplane(Ball):  # a region type that does not know its box
        def bounding_box(self):
            return None

    assert Union([Ball(0.1, 2), Halfplane(1.0, 2)]).bounding_box() is None
