"""The entry-time target's unstable side: a path is timed by its last exit from the far box (`far_exit_times`)."""

from types import SimpleNamespace

import numpy as np
import pytest

from certroa.active.dataset import CORE, FAR, QUERY, LabelledData
from certroa.active.loop import _add_labels, _targets
from certroa.active.targets import far_exit_times, regression_targets
from certroa.settings import ExpansionSettings

R = 1.0  # far box [-1, 1]^2


def _path(xs, ts, traj):
    """Recorded states on the x1 axis at times `ts`, all of trajectory `traj`."""
    P = np.zeros((len(xs), 2))
    P[:, 0] = xs
    return P, np.asarray(ts, float), np.full(len(xs), traj)


def test_unstable_path_that_stays_outside_is_timed_by_its_last_exit():
    # out at t=2, back in at t=3, out for good from t=5 on (the final run of outside states starts at t=5)
    P, t, frm = _path([0.5, 1.2, 0.9, 0.8, 1.1, 1.5], [1, 2, 3, 4, 5, 6], 0)
    out = far_exit_times(np.array([0]), np.array([100.0]), P, t, frm, R)
    assert out[0] == 5.0


def test_path_ending_inside_and_stable_paths_keep_their_decision_time():
    P0, t0, f0 = _path([0.5, 1.5, 0.7], [1, 2, 3], 0)  # unstable, last state back inside: keeps 100
    P1, t1, f1 = _path([1.5, 2.0], [1, 2], 1)  # stable (a wide swing outside): keeps 7
    P2, t2, f2 = _path([0.2, 0.3], [1, 2], 2)  # unstable and never outside: keeps 50
    out = far_exit_times(np.array([0, 1, 0, 0]), np.array([100.0, 7.0, 50.0, 9.0]), np.vstack([P0, P1, P2]),
                         np.concatenate([t0, t1, t2]), np.concatenate([f0, f1, f2]), R)
    np.testing.assert_array_equal(out, [100.0, 7.0, 50.0, 9.0])  # trajectory 3 has no recorded state


def test_exit_time_never_exceeds_the_decision_time_and_empty_input_is_identity():
    P, t, frm = _path([0.5, 3.0], [1, 20], 0)
    assert far_exit_times(np.array([0]), np.array([10.0]), P, t, frm, R)[0] == 10.0
    np.testing.assert_array_equal(far_exit_times(np.array([0]), np.array([4.0]), np.zeros((0, 2)), np.zeros(0),
                                                 np.zeros(0, int), R), [4.0])


@pytest.mark.parametrize("rule", ["far_exit", "decision"])
def test_loop_gives_a_horizon_verdict_a_negative_target_only_with_far_exit(rule):
    # a pole slip: decided at T_max = 160 (horizon), but it left the far box for good at t = 4
    st = ExpansionSettings(unstable_time=rule, surrogate="sparse")
    data = LabelledData(np.zeros((1, 2)), np.ones(1), np.full(1, CORE))
    P, t, frm = _path([0.3, 0.6, 0.9, 1.3, 1.6], [1, 2, 3, 4, 160], 0)
    res = SimpleNamespace(labels=np.array([0]), t_decide=np.array([160.0]), inherited=P, inherited_from=frm,
                          inherited_t=t, queries=1)
    kept = _add_labels(data, st, res, np.array([[0.1, 0.0]]), far_box=R)
    assert kept == 3  # the states beyond the far box are dropped
    q = data.source == QUERY
    y = regression_targets(data.y, data.t, "entry_time", tau=2.0)
    if rule == "far_exit":
        assert data.t[q][0] == 4.0
        np.testing.assert_allclose(data.t[~q][1:], [3.0, 2.0, 1.0])  # time still needed to leave the box
        assert y[q][0] == pytest.approx(-np.exp(-2.0))
    else:
        assert data.t[q][0] == 160.0
        assert abs(y[q][0]) < 1e-30  # the boundary's value: no negative evidence


def test_unstable_side_on_its_own_time_scale():
    labels = np.array([1, 1, 0, 0])
    t = np.array([2.0, 4.0, 0.5, 1.0])
    y = regression_targets(labels, t, "entry_time", tau=4.0, tau_unstable=0.5)
    np.testing.assert_allclose(y, [np.exp(-0.5), np.exp(-1.0), -np.exp(-1.0), -np.exp(-2.0)])
    # without tau_unstable both sides use tau (sessions 4-8)
    np.testing.assert_allclose(regression_targets(labels, t, "entry_time", tau=4.0)[2:], -np.exp(-t[2:] / 4.0))


@pytest.mark.parametrize("scale", ["own", "stable"])
def test_loop_times_the_unstable_side_by_the_unstable_queries_median(scale):
    st = ExpansionSettings(unstable_scale=scale, unstable_floor=0.0)  # the time scales alone (no floor)
    data = LabelledData(np.zeros((1, 2)), np.ones(1), np.full(1, CORE), np.zeros(1))
    data.add(np.ones((1, 2)) * 5, np.zeros(1), FAR, np.zeros(1))
    data.add(np.ones((5, 2)) * 0.1, np.array([1, 1, 1, 0, 0]), QUERY, np.array([10.0, 20.0, 30.0, 1.0, 3.0]))
    y, tau, tau_u = _targets(data, st)
    assert tau == 20.0
    assert tau_u == (2.0 if scale == "own" else 20.0)
    np.testing.assert_allclose(y[-2:], -np.exp(-np.array([1.0, 3.0]) / tau_u))
    assert y[1] == -1.0  # a far pseudo-negative (T = 0) stays at -1 on either scale


@pytest.mark.parametrize("floor", [0.0, 0.5])
def test_unstable_floor_keeps_the_unstable_side_at_most_minus_f(floor):
    labels = np.array([1, 1, 0, 0, 0])
    t = np.array([0.0, 200.0, 0.0, 1.0, 200.0])  # 200 tau: the boundary's ~0 without a floor
    y = regression_targets(labels, t, "entry_time", tau=1.0, unstable_floor=floor)
    np.testing.assert_allclose(y[:2], [1.0, np.exp(-200.0)])  # the stable side never moves
    np.testing.assert_allclose(y[2:], -(floor + (1 - floor) * np.exp(-t[2:])))
    assert y[2] == -1.0 and y[-1] == pytest.approx(-floor, abs=1e-80)
    # the loop passes the setting through
    st = ExpansionSettings(unstable_floor=floor)
    data = LabelledData(np.zeros((1, 2)), np.ones(1), np.full(1, CORE), np.zeros(1))
    data.add(np.full((2, 2), 0.1), np.array([1, 0]), QUERY, np.array([1.0, 500.0]))
    assert _targets(data, st)[0][-1] == pytest.approx(-floor, abs=1e-80)
