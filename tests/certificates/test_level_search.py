"""`largest_level`'s search and `level_on_sphere_lower_bound`'s branch and bound against exact answers.

The search is run against a stand-in verifier whose provable levels are exactly `c <= c_true` (monkeypatched into
`levels`), so the answer, the bracket and every level tried are known: the result must be a level the verifier
proved, within `1 + rel_tol` of `c_true`, found by doubling / quartering from `c_init` and geometric bisection.
The sphere bound is checked against `lambda_min(P) R^2`, the exact minimum of `x^T P x` on `||x|| = R`.
"""

import importlib
import math
from types import SimpleNamespace

import numpy as np
import pytest
from mutants import NaNValueBelow

from certroa.certificates import QuadraticCandidate
from certroa.errors import ConfigError

levels = importlib.import_module("certroa.certificates.levels")


class _Threshold:
    """Stand-in for `verify_level`: verified exactly when `c <= c_true`; records every call."""

    def __init__(self, c_true):
        self.c_true, self.calls = c_true, []

    def __call__(self, system, candidate, c, **kw):
        self.calls.append((c, kw))
        ok = c <= self.c_true
        return SimpleNamespace(verified=ok, status="verified" if ok else "refuted", time_s=0.12345, c=c)


@pytest.fixture
def threshold(monkeypatch):
    def make(c_true):
        stub = _Threshold(c_true)
        monkeypatch.setattr(levels, "verify_level", stub)
        return stub
    return make


@pytest.mark.parametrize("c_true, c_init", [(3.7, 0.01), (3.7, 100.0), (0.37, 0.37), (1e-3, 5.0)])
def test_the_largest_level_is_proven_and_within_rel_tol(threshold, c_true, c_init):
    stub = threshold(c_true)
    res = levels.largest_level("sys", "cand", c_init=c_init, rel_tol=0.02, exclude="E", domain="D", settings="S",
                               cell_test="T", executor="X")
    assert res.c <= c_true and res.c > c_true / 1.02 ** 2  # proven, and near the limit
    assert res.verdict is not None and res.verdict.verified and res.verdict.c == res.c
    tried = [c for c, _ in stub.calls]
    assert [h[0] for h in res.history] == tried and tried[0] == c_init
    assert [h[1] for h in res.history] == ["verified" if c <= c_true else "refuted" for c in tried]
    assert all(h[2] == 0.123 for h in res.history)  # each call's time, to the millisecond
    # doublings (quarterings) up to the bracket, then about log2(log 4 / log 1.02) = 6 geometric means
    assert 0.0 < res.time_s < 60.0 and len(tried) <= abs(math.log2(c_true / c_init)) + 9
    # the bracket at the end is tight: the smallest refuted level tried is within 1 + rel_tol of the answer
    refuted = min(c for c in tried if c > c_true)
    assert refuted / res.c <= 1.02 + 1e-12
    # every call passes the caller's arguments through
    assert all(kw == dict(exclude="E", domain="D", settings="S", cell_test="T", executor="X") for _, kw in stub.calls)


def test_the_search_doubles_up_and_quarters_down_then_bisects_geometrically(threshold):
    stub = threshold(5.0)
    levels.largest_level("sys", "cand", c_init=1.0, rel_tol=0.02)
    tried = [c for c, _ in stub.calls]
    assert tried[:4] == [1.0, 2.0, 4.0, 8.0]  # doubling while proven
    assert tried[4] == pytest.approx(math.sqrt(4.0 * 8.0), rel=1e-15)  # then the geometric mean of the bracket
    stub = threshold(0.05)
    levels.largest_level("sys", "cand", c_init=1.0, rel_tol=0.02)
    tried = [c for c, _ in stub.calls]
    assert tried[:3] == [1.0, 0.25, 0.0625] and tried[3] == 0.015625  # quartering while refuted
    assert tried[4] == pytest.approx(math.sqrt(0.015625 * 0.0625), rel=1e-15)


def test_the_search_stops_at_rel_tol_and_at_max_iter(threshold):
    stub = threshold(3.0)
    res = levels.largest_level("sys", "cand", c_init=1.0, rel_tol=0.5)
    lo = max(c for c, _ in stub.calls if c <= 3.0)
    hi = min(c for c, _ in stub.calls if c > 3.0)
    # 1, 2 (proven), 4 (refuted): 4 / 2 > 1.5, so sqrt(8) (proven): 4 / sqrt(8) <= 1.5 stops
    assert res.c == lo == math.sqrt(8.0) and hi == 4.0 and len(stub.calls) == 4
    stub = threshold(3.0)
    res = levels.largest_level("sys", "cand", c_init=1.0, rel_tol=1e-9, max_iter=5)
    assert len(stub.calls) == 5 and res.c <= 3.0 and res.c == max(c for c, _ in stub.calls if c <= 3.0)


def test_a_level_nothing_proves_gives_zero_and_no_verdict(threshold):
    stub = threshold(-1.0)  # nothing is provable
    res = levels.largest_level("sys", "cand", c_init=1.0, rel_tol=0.02)
    assert res.c == 0.0 and res.verdict is None
    tried = [c for c, _ in stub.calls]
    # quartering down to c_init * 1e-8, then the search gives up (the first level below that is the last tried)
    assert tried[-1] >= 1e-8 > tried[-1] / 4 and all(b == a / 4 for a, b in zip(tried, tried[1:], strict=False))
    assert len(tried) == 14  # 4^-13 = 1.5e-8 is the last


def test_the_default_settings_are_the_verifier_defaults(threshold):
    stub = threshold(1.9)
    res = levels.largest_level("sys", "cand", c_init=0.5)
    assert all(kw["settings"] == levels.VerifierSettings() and kw["exclude"] is None for _, kw in stub.calls)
    assert 1.9 / 1.02 <= res.c <= 1.9  # the default rel_tol is 2 %


def test_c_upper_caps_the_search_below_a_known_unprovable_level(threshold):
    stub = threshold(100.0)  # everything below 100 is provable, but c_upper = 2 says 2 is not
    res = levels.largest_level("sys", "cand", c_init=10.0, rel_tol=0.02, c_upper=2.0)
    tried = [c for c, _ in stub.calls]
    assert max(tried) < 2.0 and tried[0] == pytest.approx(2.0 / 1.04, rel=1e-15)  # c_init pulled below the cap
    # 2 / 1.04 proven, then the geometric mean 2 / 1.04^(1/2): 2 / it = 1.0198 <= 1.02 stops
    assert res.c == pytest.approx(2.0 / math.sqrt(1.04), rel=1e-15) and len(tried) == 2
    stub = threshold(100.0)
    res = levels.largest_level("sys", "cand", c_init=0.5, rel_tol=0.02, c_upper=2.0)
    assert stub.calls[0][0] == 0.5 and max(c for c, _ in stub.calls) < 2.0 and res.c > 2.0 / 1.02 ** 2
    stub = threshold(1.0)  # the cap is above the true limit: the verifier decides below it
    res = levels.largest_level("sys", "cand", c_init=0.5, rel_tol=0.02, c_upper=2.0)
    assert 1.0 / 1.02 <= res.c <= 1.0
    stub = threshold(0.1)  # a cap below 1 is a cap like any other
    res = levels.largest_level("sys", "cand", c_init=0.05, rel_tol=0.02, c_upper=0.5)
    assert 0.1 / 1.02 <= res.c <= 0.1 and max(c for c, _ in stub.calls) < 0.5


@pytest.mark.parametrize("kw", [dict(c_init=0.0), dict(c_init=-1.0), dict(c_init=float("nan")),
                                dict(c_init=1.0, rel_tol=0.0), dict(c_init=1.0, rel_tol=float("nan")),
                                dict(c_init=1.0, c_upper=0.0), dict(c_init=1.0, c_upper=float("nan"))])
def test_bad_search_arguments_are_refused(threshold, kw):
    stub = threshold(1.0)
    with pytest.raises(ConfigError, match="^(largest_level needs c_init > 0 and rel_tol > 0|largest_level: c_upper "
                                          "must be > 0)$"):
        levels.largest_level("sys", "cand", **kw)
    assert stub.calls == []


# -- the sphere bound -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("P, R", [(np.diag([1.0, 4.0]), 1.0), (np.array([[2.0, 1.0], [1.0, 2.0]]), 0.5),
                                  (np.diag([4.0, 1.0, 9.0]), 2.0)])
def test_sphere_bound_is_safe_and_tight(P, R):
    exact = float(np.linalg.eigvalsh(P)[0]) * R * R  # lambda_min of these P is 1 exactly, up to eigvalsh's ulp
    lb, ub = levels.level_on_sphere_lower_bound(QuadraticCandidate(P), R, rel_tol=1e-3)
    assert lb <= exact * (1 - 1e-12) and ub >= exact * (1 - 1e-12)  # ub is attained at a sphere point
    assert ub - lb <= 1e-3 * ub and exact - lb <= 2e-3 * exact  # tight up to rel_tol


def test_sphere_bound_without_a_bound_somewhere_is_no_bound():
    lb, ub = levels.level_on_sphere_lower_bound(NaNValueBelow(np.diag([1.0, 4.0])), 1.0, max_cells=2_000)
    assert lb == -np.inf and 1.0 <= ub <= 4.0


class _Counting(QuadraticCandidate):
    def __init__(self, P):
        super().__init__(P)
        self.sizes = []

    def cell_bounds(self, lo, hi):
        self.sizes.append(lo.shape[0])
        return super().cell_bounds(lo, hi)


def test_sphere_bound_stays_within_its_cell_budget():
    cand = _Counting(np.diag([1.0, 4.0]))
    lb, ub = levels.level_on_sphere_lower_bound(cand, 1.0, rel_tol=1e-15, max_cells=30, max_rounds=12)
    assert max(cand.sizes) <= 30 and 2 * cand.sizes[-1] > 30  # stopped by the budget, not by rel_tol ...
    assert len(cand.sizes) < 12  # ... nor by the rounds
    assert lb <= 1.0 <= ub


def test_only_cells_meeting_the_sphere_are_kept_and_r_must_be_positive():
    # P = diag(1, 4), R = 1: the minimum 1 is at (+-1, 0); one round on a 4 x 4 grid of [-1, 1]^2 keeps the 12
    # boundary cells (the 4 inner cells lie inside the sphere, ||far corner|| = 0.707 < 1)
    lb, ub = levels.level_on_sphere_lower_bound(QuadraticCandidate(np.diag([1.0, 4.0])), 1.0, max_rounds=1)
    # the best sphere point: the centre (0.75, 0.25) pushed out to the sphere, V = (0.5625 + 4 0.0625) / 0.625
    assert ub == pytest.approx(1.3, rel=1e-12)
    assert lb <= 1.0
    lb, ub = levels.level_on_sphere_lower_bound(QuadraticCandidate(np.diag([1.0, 4.0])), 1.0, max_rounds=0)
    assert lb == -np.inf and ub == np.inf  # no round: no bound either way
    for R in (0.0, -1.0, float("nan")):
        with pytest.raises(ConfigError, match="^the sphere radius R must be positive$"):
            levels.level_on_sphere_lower_bound(QuadraticCandidate(np.eye(2)), R)
