"""All rays at once (`boundary_points`) give each ray's radius of the one-ray bisection it replaced."""

import numpy as np
import pytest

from certroa.evaluation import Slice
from certroa.evaluation.plots import boundary_point, boundary_points
from certroa.regions import Ball, QuadraticSublevel, Union


def one_ray(region, sl, d, iters=40):
    """The scalar bisection of the earlier `boundary_point` (the reference)."""
    d = np.asarray(d, float) / np.linalg.norm(d)
    hi = np.sqrt(2) * sl.window
    inside = lambda r: bool(region.contains(sl.embed((r * d)[None, :]))[0])  # noqa: E731
    if not inside(0.0):
        return 0.0
    if inside(hi):
        return hi
    rs = np.linspace(0.0, hi, 200)
    k = int(np.argmin(region.contains(sl.embed(rs[:, None] * d[None, :]))))
    lo, hi = rs[k - 1], rs[k]
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if inside(mid) else (lo, mid)
    return lo


REGIONS = {"ellipse": QuadraticSublevel(np.array([[2.0, 0.4, 0.0], [0.4, 1.0, 0.0], [0.0, 0.0, 1.0]]), 0.3,
                                        name="e"),
           # a non-convex set: a ray leaves, re-enters the second ball; the first exit counts
           "two balls": Union([Ball(0.3, 3), Ball(0.25, 3, center=[0.6, 0.0, 0.0])], name="u"),
           "off the SEP": Ball(0.2, 3, center=[0.6, 0.0, 0.0]),
           "the whole window": Ball(5.0, 3)}


@pytest.mark.parametrize("name", sorted(REGIONS))
def test_every_ray_matches_the_one_ray_bisection(name):
    region, sl = REGIONS[name], Slice((0, 1), 3, 1.0)
    a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    D = np.column_stack([np.cos(a), np.sin(a)])
    got = boundary_points(region, sl, D)
    want = np.array([one_ray(region, sl, d) for d in D])
    assert np.array_equal(got, want)
    assert boundary_point(region, sl, D[5]) == want[5]
