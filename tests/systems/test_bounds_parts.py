"""The parts of `systems.bounds` the region-level bound tests do not reach (issue #20, mutation survivors of
bounds.py): the offset norm `sup ||Df - A||_2` against its sampled value at the box's corners and inside, the
window argument, the ball's sub-boxes with a centre, and the bound's region label."""

import itertools

import numpy as np
import pytest

from certroa.systems.bounds import ball_boxes, bounds_box, bounds_window, offset_norm


def test_offset_norm_holds_at_every_corner_and_inside(cases):
    """Both ends of the Jacobian enclosure count: the sampled `||Df(x) - A||_2` at the corners of boxes far from
    A's point (where Df(x) - A has both signs across the box) and at interior points stays below the bound."""
    rng = np.random.default_rng(3)
    system = cases["case1"]
    A = system.jacobian(np.zeros((1, system.n)))[0]
    centres = rng.uniform(-1.5, 1.5, (40, system.n))
    lo, hi = centres - 0.4, centres + 0.4
    bound = offset_norm(system, A, lo, hi)
    corners = np.array(list(itertools.product((0.0, 1.0), repeat=system.n)))
    for k in range(lo.shape[0]):
        X = np.vstack([lo[k] + corners * (hi[k] - lo[k]), rng.uniform(lo[k], hi[k], (50, system.n))])
        sampled = np.linalg.norm(system.jacobian(X) - A, ord=2, axis=(1, 2)).max()
        assert sampled <= bound[k]
    # and it is not trivially large: within 3x of the sampled maximum on these boxes
    X = rng.uniform(lo[0], hi[0], (2000, system.n))
    assert bound[0] <= 3.0 * np.linalg.norm(system.jacobian(X) - A, ord=2, axis=(1, 2)).max()


def test_bounds_window_takes_its_window(cases):
    system = cases["case1"]
    small, default = bounds_window(system, window=0.1), bounds_window(system)
    assert small == bounds_box(system, -0.1 * np.ones(system.n), 0.1 * np.ones(system.n))
    assert small.f < default.f and small.region.startswith("box [-0.1")
    assert default.region == f"box {[-system.evaluation.window] * system.n} .. {[system.evaluation.window] * system.n}"


@pytest.mark.parametrize("n,split", [(2, 8), (3, 6)])
def test_ball_boxes_cover_the_ball_around_its_centre(n, split):
    """Every sampled point of the ball (centre c, radius r) lies in a sub-box; every sub-box meets the ball; the
    grid is split^n on the bounding box, minus the corner boxes that miss it."""
    rng = np.random.default_rng(4)
    c, r = rng.uniform(-1, 1, n), 0.7
    lo, hi = ball_boxes(n, r, split, c)
    assert lo.shape == hi.shape and lo.shape[1] == n and 0 < lo.shape[0] < split**n
    assert np.allclose(hi - lo, 2 * r / split)
    d = rng.normal(size=(5000, n))
    X = c + d / np.linalg.norm(d, axis=1, keepdims=True) * r * rng.uniform(0, 1, (5000, 1)) ** (1 / n)
    inside = np.any(np.all((X[:, None] >= lo[None] - 1e-12) & (X[:, None] <= hi[None] + 1e-12), axis=2), axis=1)
    assert inside.all()
    nearest = np.clip(c, lo, hi)
    assert np.all(np.sum((nearest - c) ** 2, axis=1) <= r**2 * (1 + 1e-12))
    assert np.allclose(lo.min(axis=0), c - r) and np.allclose(hi.max(axis=0), c + r)
    lo1, hi1 = ball_boxes(n, r)                      # defaults: one box, the bounding box around 0
    assert np.array_equal(lo1, -r * np.ones((1, n))) and np.array_equal(hi1, r * np.ones((1, n)))
