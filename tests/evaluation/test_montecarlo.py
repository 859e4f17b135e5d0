"""The paper's ROA-size metric against exact areas (ellipse, disc, ball)."""

import math

import numpy as np
import pytest

from certroa.errors import ConfigError
from certroa.evaluation import Slice, evaluate_region, grid_slice, mc_box, mc_slice
from certroa.regions import Ball, QuadraticSublevel


def ellipse(a, b, n=2, pair=(0, 1)):
    """{x: (x_i/a)^2 + (x_j/b)^2 <= 1} on the slice; other coordinates weighted too (they are 0 there)."""
    P = np.eye(n) * 3.0
    P[pair[0], pair[0]], P[pair[1], pair[1]] = 1 / a**2, 1 / b**2
    return QuadraticSublevel(P, 1.0, kind="reference", status="inconclusive")


def test_monte_carlo_matches_exact_ellipse_area():
    sl = Slice((0, 1), 2, 1.0)
    exact = 100 * math.pi * 0.6 * 0.3 / 4.0
    est = mc_slice(ellipse(0.6, 0.3), sl, 200_000, seed=1)
    assert est.samples == 200_000
    assert abs(est.pct - exact) < 4 * est.stderr
    assert 0.05 < est.stderr < 0.15  # sqrt(p(1-p)/N) for p ~ 0.14


def test_slice_of_4d_ellipse_uses_the_right_coordinates():
    sl = Slice((1, 3), 4, 0.8)
    exact = 100 * math.pi * 0.5 * 0.2 / (1.6**2)
    est = mc_slice(ellipse(0.5, 0.2, n=4, pair=(1, 3)), sl, 100_000, seed=3)
    assert abs(est.pct - exact) < 4 * est.stderr
    # the same ellipse seen on another slice is a different (smaller-axis) set
    other = mc_slice(ellipse(0.5, 0.2, n=4, pair=(1, 3)), Slice((0, 2), 4, 0.8), 100_000, seed=3)
    assert abs(other.pct - exact) > 10 * est.stderr


def test_grid_variant_brackets_the_exact_area():
    sl = Slice((0, 1), 2, 1.0)
    exact = 100 * math.pi * 0.7 * 0.4 / 4.0
    for k in (20, 80):
        est = grid_slice(ellipse(0.7, 0.4), sl, k)
        assert est.lo <= exact <= est.hi
        assert est.lo <= est.pct <= est.hi
    coarse, fine = grid_slice(ellipse(0.7, 0.4), sl, 20), grid_slice(ellipse(0.7, 0.4), sl, 160)
    assert fine.hi - fine.lo < (coarse.hi - coarse.lo) / 4  # bracket shrinks like 1/k
    assert abs(fine.pct - exact) < 0.2


def test_box_fraction_matches_ball_volume():
    r, w, n = 0.7, 1.0, 3
    exact = 100 * (4 / 3) * math.pi * r**3 / (2 * w) ** n
    est = mc_box(Ball(r, n), n, w, 100_000, seed=5)
    assert abs(est.pct - exact) < 4 * est.stderr


def test_seed_reproducible_and_seed_matters():
    sl = Slice((0, 1), 2, 1.0)
    reg = Ball(0.5, 2)
    a, b, c = (mc_slice(reg, sl, 5_000, seed=s).pct for s in (7, 7, 8))
    assert a == b
    assert a != c


def test_evaluate_region_collects_every_number():
    slices = [Slice(p, 3, 0.8) for p in ((0, 1), (0, 2), (1, 2))]
    out = evaluate_region(Ball(0.4, 3), slices, samples=20_000, seed=0, grid=40, box_samples=20_000)
    disc = 100 * math.pi * 0.16 / 1.6**2
    assert set(out["slices"]) == {"x1,x2", "x1,x3", "x2,x3"}
    for name, v in out["slices"].items():
        assert abs(v - disc) < 4 * out["slices_stderr"][name]
        assert out["grid"][name]["lo"] <= disc <= out["grid"][name]["hi"]
    assert out["mean_pct"] == pytest.approx(np.mean(list(out["slices"].values())))
    ball = 100 * (4 / 3) * math.pi * 0.4**3 / 1.6**3
    assert abs(out["box_pct"] - ball) < 4 * out["box_stderr"]


def test_bad_settings_are_rejected_with_the_fix():
    with pytest.raises(ConfigError, match="two different coordinates"):
        Slice((1, 1), 2, 1.0)
    with pytest.raises(ConfigError, match="samples"):
        mc_slice(Ball(0.5, 2), Slice((0, 1), 2, 1.0), 0, seed=0)
    with pytest.raises(ConfigError, match="R\\^3"):
        mc_slice(Ball(0.5, 3), Slice((0, 1), 2, 1.0), 10, seed=0)
