"""results.json schema and region-file round trips."""

import copy
import json

import numpy as np
import pytest

import certroa
from certroa.errors import ConfigError, RegionFileError
from certroa.pipeline import results
from certroa.regions import Ball, Box, QuadraticSublevel, Union


def doc():
    entry = {k: None for k in results.METHOD_KEYS}
    entry.update(status="verified", kind="verified", region="regions/lqr.npz", slices={"x1,x2": 2.5},
                 slices_stderr={"x1,x2": 0.03}, mean_pct=2.5, box_pct=2.5, queries=None)
    return {"schema": results.SCHEMA, "case": "case1", "n": 2, "state_names": ["x1", "x2"], "seed": 0,
            "smoke": False, "settings": {}, "methods": {"lqr": entry, "neural": results.empty_method(
                "failed", "stage not installed")}, "truth": None, "timings": {"total_s": 1.0}}


def test_valid_doc_round_trips(tmp_path):
    p = results.write(doc(), tmp_path / "results.json")
    back = results.read(tmp_path)
    assert back == json.loads(p.read_text())
    assert back["methods"]["lqr"]["slices"] == {"x1,x2": 2.5}


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.pop("seed"), "missing top-level"),
    (lambda d: d["methods"]["lqr"].pop("queries"), "lacks key"),
    (lambda d: d["methods"]["lqr"].update(status="great"), "status"),
    (lambda d: d["methods"]["lqr"]["slices"].update({"x1,x2": 120.0}), "percentage"),
    (lambda d: d["methods"]["lqr"].update(region=None), "no region file"),
    (lambda d: d["methods"]["neural"].update(error=None), "no error message"),
    (lambda d: d.update(schema="other/0"), "schema"),
    (lambda d: d["methods"]["lqr"].update(queries=-1), "non-negative"),
])
def test_violations_are_named(mutate, message):
    d = doc()
    mutate(d)
    with pytest.raises(ConfigError, match=message):
        results.validate(d)


def test_nan_becomes_null_and_comparable_drops_timings(tmp_path):
    d = doc()
    d["methods"]["lqr"]["box_pct"] = float("nan")
    results.write(d, tmp_path / "r.json")
    back = results.read(tmp_path / "r.json")
    assert back["methods"]["lqr"]["box_pct"] is None
    other = copy.deepcopy(back)
    other["timings"] = {"total_s": 99.0}
    assert results.comparable(other) == results.comparable(back)
    assert other != back


def test_read_missing_says_how_to_make_one(tmp_path):
    with pytest.raises(ConfigError, match="certroa run"):
        results.read(tmp_path)


@pytest.mark.parametrize("region", [
    Ball(0.3, 3, center=[0.1, 0.0, -0.1]),
    Box([-0.1, -0.2], [0.3, 0.4]),
    QuadraticSublevel(np.array([[2.0, 0.3], [0.3, 1.0]]), 0.4, evidence={"level": 0.4, "cells": [1, 2]}),
    Union([Ball(0.2, 2), Box([0.1, 0.1], [0.6, 0.2])], name="proposed"),
])
def test_load_region_round_trip(tmp_path, region):
    path = region.save(tmp_path / "r")
    back = certroa.load_region(path)
    X = np.random.default_rng(0).uniform(-1, 1, (5_000, region.n))
    assert type(back) is type(region)
    assert np.array_equal(back.contains(X), region.contains(X))
    assert 0 < region.contains(X).sum() < len(X)  # the check can fail: points on both sides
    assert (back.name, back.kind, back.status, back.evidence) == (region.name, region.kind, region.status,
                                                                  region.evidence)


def test_load_region_bad_file(tmp_path):
    (tmp_path / "x.npz").write_bytes(b"not a zip")
    with pytest.raises(RegionFileError, match="not a certroa region file"):
        certroa.load_region(tmp_path / "x.npz")
