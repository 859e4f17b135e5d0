"""MaskCache: a region's membership on a point set is computed once, and a cached answer is the region's own."""

import numpy as np

from certroa.evaluation import evaluate_region, slices_of
from certroa.evaluation.masks import MaskCache, digest
from certroa.evaluation.montecarlo import contains_batched
from certroa.regions import QuadraticSublevel
from certroa.systems import load_case


class Counting(QuadraticSublevel):
    """An ellipse that counts the rows it is asked about."""

    rows = 0

    def _contains(self, X):
        self.rows += X.shape[0]
        return super()._contains(X)


def test_same_states_are_evaluated_once_and_answered_alike():
    region = Counting(np.diag([1.0, 2.0]), 0.3, name="e")
    view = MaskCache().wrap(region)
    X = np.random.default_rng(0).uniform(-1, 1, (500, 2))
    first = view.contains(X)
    again = view.contains(X.copy())  # another array, the same states
    assert region.rows == 500
    assert np.array_equal(first, region.contains(X)) and np.array_equal(again, first)
    assert view.stats.to_dict() == {"calls": 2, "hits": 1, "rows_evaluated": 500, "rows_served": 500}


def test_other_states_small_calls_and_a_disabled_cache_go_to_the_region():
    region = Counting(np.eye(2), 0.3, name="e")
    X = np.random.default_rng(1).uniform(-1, 1, (300, 2))
    view = MaskCache().wrap(region)
    view.contains(X)
    Y = X.copy()
    Y[7, 0] = np.nextafter(Y[7, 0], 2.0)  # one state one ulp away: a new point set
    assert np.array_equal(view.contains(Y), region.contains(Y))
    view.contains(X[:3])
    view.contains(X[:3])  # under min_rows: never cached
    assert region.rows == 300 + 300 + 300 + 3 + 3  # (the direct region.contains(Y) above counts too)
    off = MaskCache(enabled=False).wrap(Counting(np.eye(2), 0.3, name="f"))
    off.contains(X)
    off.contains(X)
    assert off.region.rows == 600 and off.stats.hits == 0


def test_a_caller_cannot_change_a_stored_mask():
    view = MaskCache().wrap(QuadraticSublevel(np.eye(2), 0.3, name="e"))
    X = np.zeros((100, 2))
    m = view.contains(X)
    m[:] = False
    assert view.contains(X).all()


def test_the_view_is_the_region_for_everything_else():
    region = QuadraticSublevel(np.eye(2), 0.3, name="e")
    cache = MaskCache()
    view = cache.wrap(region)
    assert cache.wrap(region) is view and cache.wrap(view) is view
    assert (view.n, view.name, view.kind, view.status) == (2, "e", region.kind, region.status)
    assert np.array_equal(view.P, region.P)


def test_evaluation_numbers_are_the_same_through_the_cache():
    system = load_case("case1")
    slices = slices_of(system)
    region = Counting(np.diag([1.0, 2.0]), 0.3, name="e")
    plain = evaluate_region(region, slices, 3000, 0, grid=12, box_samples=800)
    view = MaskCache().wrap(Counting(np.diag([1.0, 2.0]), 0.3, name="e"))
    assert evaluate_region(view, slices, 3000, 0, grid=12, box_samples=800) == plain
    rows = view.region.rows
    assert evaluate_region(view, slices, 3000, 0, grid=12, box_samples=800) == plain
    assert view.region.rows == rows  # the second evaluation asked the region nothing


def test_digest_sees_shape_and_content():
    X = np.arange(12.0).reshape(6, 2)
    assert digest(X) == digest(X.copy()) != digest(X.reshape(4, 3))
    assert digest(X) != digest(X + 1e-300)
    assert np.array_equal(contains_batched(MaskCache().wrap(QuadraticSublevel(np.eye(2), 30.0, name="e")), X),
                          np.arange(6) < 2)  # |x|^2 = 1, 13, 41, ...: the first two
