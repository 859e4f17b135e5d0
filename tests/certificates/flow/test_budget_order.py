"""`FlowSettings.budget_order`: which cells of the round in which the box budget ends are integrated
(`certify.budget_order`), on the spiral of `test_certify_parts.py` (ROA: the open unit disk, known exactly).

The ordering only steers work: every proven box must still lie in the disk, and a cell's promise must be its
parent's stop time over the parent's probe time (checked against the parents' own integration)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from certroa.certificates import sep_neighbourhood
from certroa.certificates.flow import FlowSettings, certify_flow
from certroa.certificates.flow import certify as cf
from certroa.certificates.flow.integrate import integrate
from certroa.certificates.flow.probe import Probe
from certroa.certificates.flow.step2 import make_step
from certroa.certificates.flow.targets import TargetSet, targets_of
from certroa.systems import generic

SETTINGS = FlowSettings(window=1.2, grid=4, max_depth=2, box_grid=4, box_depth=3, t_max=12.0, width_limit=0.5,
                        domain=3.0, max_boxes=60, probe=True)


@pytest.fixture(scope="module")
def spiral():
    return generic(lambda x: ca.vertcat((x[0] ** 2 + x[1] ** 2 - 1.0) * x[0] - x[1],
                                        (x[0] ** 2 + x[1] ** 2 - 1.0) * x[1] + x[0]), 2, name="spiral")


def test_budget_order_by_probe_and_by_progress():
    tprobe = np.array([3.0, 1.0, 2.0, 1.0, 5.0])
    promise = np.array([0.2, 0.9, 0.9, 0.1, 0.0])
    assert list(cf.budget_order(tprobe, promise, "probe")) == [1, 3, 2, 0, 4]     # stable on the tie 1, 3
    # the highest promise first, ties (cells 1 and 2) by the shorter probe flow
    assert list(cf.budget_order(tprobe, promise, "progress")) == [1, 2, 0, 3, 4]


def test_fair_order_cuts_every_group_at_the_same_fraction():
    tprobe = np.arange(1.0, 7.0)
    promise = np.array([0.9, 0.8, 0.7, 0.1, 0.2, 0.3])
    group = np.array([[0, 1, 1], [0, 1, 1], [0, 1, 1], [0, 1, 0], [0, 1, 0], [0, 1, 0]])   # two slice planes
    order = cf.budget_order(tprobe, promise, "fair", group)
    assert list(order) == [0, 5, 1, 4, 2, 3]       # alternating, each plane in its own promise order
    for k in range(1, 7):                          # any budget k: the planes' shares differ by at most one cell
        first = order[:k]
        assert abs(int(np.sum(first < 3)) - int(np.sum(first >= 3))) <= 1
    # one group: the progress order itself
    assert list(cf.budget_order(tprobe, promise, "fair", np.zeros((6, 2)))) == list(
        cf.budget_order(tprobe, promise, "progress"))


def test_progress_order_integrates_the_children_of_the_parents_that_got_furthest(spiral, monkeypatch):
    K = sep_neighbourhood(spiral)
    calls = []
    real = cf.budget_order

    def spy(tprobe, promise, rule, group=None):
        order = real(tprobe, promise, rule, group)
        calls.append((tprobe.copy(), promise.copy(), order))
        return order

    monkeypatch.setattr(cf, "budget_order", spy)
    s = SETTINGS.replace(budget_order="progress")
    R = cf.certify_flow(spiral, K, s, slices=None, box=True, progress=False)
    F = cf.certify_flow(spiral, K, s.replace(budget_order="fair"), slices=None, box=True, progress=False)
    assert F.evidence["stats"]["integrated"] == s.max_boxes     # one group (the window tree): the same cells
    assert np.array_equal(F.boxes["lo"], R.boxes["lo"]) and len(calls) == 2
    calls.pop()
    st = R.evidence["stats"]
    assert st["integrated"] == s.max_boxes and len(calls) == 1               # the budget ended inside one round
    tprobe, promise, order = calls[0]
    assert promise.max() > 0 and np.unique(promise).size > 2       # the parents' flows got to different shares
    budget = s.max_boxes - R.evidence["history"][-2]["integrated"]
    chosen = order[:budget]
    assert promise[chosen].min() >= promise[order[budget:]].max()            # the best parents' children chosen
    # soundness does not depend on the order: every proven box lies in the disk (convex: check its corners)
    lo, hi = R.boxes["lo"], R.boxes["hi"]
    for X in (lo, hi, np.stack([lo[:, 0], hi[:, 1]], 1), np.stack([hi[:, 0], lo[:, 1]], 1)):
        assert np.all(np.sum(X ** 2, axis=1) < 1.0)
    # the same budget in probe order proves boxes of the same kind, and both runs are deterministic
    P = certify_flow(spiral, K, SETTINGS, slices=None, box=True, progress=False)
    assert P.evidence["stats"]["integrated"] == s.max_boxes
    again = cf.certify_flow(spiral, K, s, slices=None, box=True, progress=False)
    assert np.array_equal(again.boxes["lo"], R.boxes["lo"])


def test_promise_is_the_parents_stop_time_over_its_probe_time(spiral):
    """Round 0 by hand: integrate the root cells, then every child's promise in round 1 equals its parent's
    `t_stop / t_probe` (the children inherit it through `_split`'s owner index)."""
    from certroa.certificates.flow import cells as cl

    K = sep_neighbourhood(spiral)
    s = SETTINGS.replace(box_grid=8).resolve(spiral)          # root edges 0.3, below the width limit
    roots = cl.window_cells(2, s.window, s.box_grid)
    tp = Probe(spiral, K, s.t_max, s.domain).times(roots.centre)
    todo = np.flatnonzero(np.isfinite(tp))
    out = integrate(make_step(spiral, s), TargetSet(list(targets_of(K, spiral))), roots.lo[todo], roots.hi[todo], s)
    share = out.t / tp[todo]
    failed = out.reason != 1
    assert failed.any()
    seen = []
    real = cf.budget_order

    def spy(tprobe, promise, rule, group=None):
        seen.append(promise.copy())
        return real(tprobe, promise, rule, group)

    mp = pytest.MonkeyPatch()
    mp.setattr(cf, "budget_order", spy)
    try:   # budget: the roots and one child, so round 1 is cut
        cf.certify_flow(spiral, K, s.replace(budget_order="progress", max_boxes=todo.size + 1, max_depth=0,
                                             box_depth=1), slices=None, box=True, progress=False)
    finally:
        mp.undo()
    assert len(seen) == 1
    # every child's promise is a failed integrated root's share, or 0 (a root the probe skipped, split anyway)
    vals = np.unique(seen[0])
    assert np.isin(vals, np.append(share[failed], 0.0)).all() and (vals > 0).any()


def test_budget_order_resolves_by_dimension_and_an_explicit_choice_wins():
    from certroa.settings.flow import DEFAULTS_BY_DIMENSION

    base = FlowSettings(window=1.0, t_max=5.0)

    class Sys:
        def __init__(self, n):
            self.n = n

    for n in (2, 4, 6, 10):
        key = max(d for d in DEFAULTS_BY_DIMENSION if d <= n)
        want = DEFAULTS_BY_DIMENSION[key].get("budget_order", "probe")
        assert base.resolve(Sys(n)).budget_order == want
    assert base.resolve(Sys(4)).budget_order == "progress" and base.resolve(Sys(6)).budget_order == "probe"
    assert base.replace(budget_order="fair").resolve(Sys(4)).budget_order == "fair"
