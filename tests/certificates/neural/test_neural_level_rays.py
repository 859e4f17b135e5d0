"""`LevelRays` (session 11): V sampled along the rays once per network, then the level search's boxes at any level.

The boxes are a search aid (the verifier proves V > c on a box's faces before anything is claimed); these tests
check that the cached rays give the box that sampling the same rays afresh at that level gives, for every level
of one network, and that the box holds the sampled part of `{V <= c}` on those rays.
"""

from __future__ import annotations

import numpy as np
import pytest

from certroa.certificates.neural.candidate import NeuralCandidate
from certroa.certificates.neural.certify import LevelRays
from certroa.certificates.neural.network import LyapunovNet


def _fresh_box(cand, c, R, d, steps, margin):
    """The per-call computation of the level search before the cache: V on the rays at this level."""
    n = cand.n
    t = np.linspace(0.0, R * np.sqrt(n), steps + 1)[1:]
    X = (d[:, None, :] * t[None, :, None]).reshape(-1, n)
    inside = np.all(np.abs(X) <= R, axis=1)
    v = np.full(X.shape[0], np.inf)
    v[inside] = cand.value(X[inside])
    out = (v > c).reshape(d.shape[0], steps)
    first = np.where(out.any(1), out.argmax(1), steps - 1)
    b = np.minimum(np.max(np.abs(d * t[first][:, None]), axis=0) * margin, R)
    return None if np.all(b >= R) else (-b, b)


@pytest.mark.parametrize("n", [2, 4])
def test_cached_rays_give_the_fresh_box_at_every_level(n):
    cand = NeuralCandidate(LyapunovNet(n, (8, 8), seed=1).arrays())
    R = 1.0
    rays = LevelRays(cand, R, np.random.default_rng(5), dirs=300, steps=80)
    np.testing.assert_array_equal(rays.v[np.isfinite(rays.v)],
                                  cand.value((rays.d[:, None, :] * rays.t[None, :, None]).reshape(-1, n)[
                                      np.isfinite(rays.v).ravel()]))
    levels = np.quantile(rays.v[np.isfinite(rays.v)], [0.01, 0.05, 0.2, 0.5])
    last = np.zeros(n)
    for c in levels:
        for margin in (1.0, 1.2, 1.6):
            got, ref = rays.box(c, margin), _fresh_box(cand, c, R, rays.d, 80, margin)
            assert (got is None) == (ref is None)
            if got is not None:
                np.testing.assert_array_equal(got[0], ref[0])
                np.testing.assert_array_equal(got[1], ref[1])
        box = rays.box(c, 1.0)
        b = R * np.ones(n) if box is None else box[1]
        assert np.all(b >= last)  # a higher level never gets a smaller box
        last = b


def test_box_holds_the_sampled_set_before_the_first_exit():
    """Every ray state of `{V <= c}` before the ray first leaves the set lies in the box (margin 1)."""
    cand = NeuralCandidate(LyapunovNet(2, (8, 8), seed=2).arrays())
    R = 2.0
    rays = LevelRays(cand, R, np.random.default_rng(0), dirs=500, steps=200)
    c = float(np.quantile(rays.v[np.isfinite(rays.v)], 0.05))
    lo, hi = rays.box(c, 1.0)
    out = rays.v > c
    first = np.where(out.any(1), out.argmax(1), rays.steps - 1)
    for k in range(rays.d.shape[0]):
        X = rays.d[k] * rays.t[:first[k], None]
        assert np.all((X >= lo - 1e-12) & (X <= hi + 1e-12))
