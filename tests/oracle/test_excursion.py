"""The divergence rule `sup_t ||x(t)|| < rho_max` on trajectories that leave the ball and come back, and the oracle
against scipy at strict settings (rtol 1e-10) (issue #20).

`excursion()`: `x1' = -2 x1 + K x2, x2' = -x2` is linear and globally stable, but from `(a, b)` it swings out,
`x1(t) = a e^-2t + K b (e^-t - e^-2t)` (peak `K b / 4` at `t = ln 2` for a = 0), and comes back.  With K = 30 the
start `(0, 1)` peaks at `||x|| = 7.52`, between rho_max = 5 and 2 rho_max: the paper's rule labels it unstable
(`diverged`), a divergence test at 2 rho_max would call it converged.  The exact solution gives the true label.
"""

import casadi as ca
import numpy as np
import pytest
from reference import reference_labels

from certroa.oracle import OracleSettings, SimulationOracle
from certroa.systems import generic

K = 30.0
STRICT = dict(rtol=1e-10, atol=1e-12)


def excursion():
    return generic(lambda x: ca.vertcat(-2 * x[0] + K * x[1], -x[1]), 2, name="excursion")


def exact_path(x0, t):
    """`(len(t), 2)` exact states of `excursion()` from x0 at times t."""
    a, b = x0
    e1, e2 = np.exp(-t), np.exp(-2 * t)
    return np.stack([a * e2 + K * b * (e1 - e2), b * e1], 1)


def exact_label(x0, s, grid=50_001):
    """`(label, relative distance of the trajectory to a label threshold)` by the rule of paper eq. oracle."""
    nrm = np.linalg.norm(exact_path(x0, np.linspace(0.0, s.t_max, grid)), axis=1)
    label = int(nrm.max() < s.rho_max and nrm[-1] < s.eps_s)
    return label, min(abs(nrm.max() / s.rho_max - 1), abs(nrm[-1] / s.eps_s - 1))


def test_an_excursion_past_rho_max_is_unstable():
    """Kills the mutant "divergence test at 2 rho_max": the state swings to 1.5 rho_max and back."""
    system = excursion()
    oracle = SimulationOracle(system)
    s = oracle.settings
    peak = np.linalg.norm(exact_path((0.0, 1.0), np.linspace(0, 5, 50_001)), axis=1).max()
    assert s.rho_max < peak < 2 * s.rho_max and exact_label((0.0, 1.0), s)[0] == 0
    res = oracle.label(np.array([[0.0, 1.0], [0.0, 0.5]]))  # the second peaks at 3.76 < rho_max
    assert res.labels.tolist() == [0, 1] and res.reasons.tolist() == ["diverged", "converged"]
    t = np.linspace(0, np.log(2), 100_001)
    t_cross = t[np.argmax(np.linalg.norm(exact_path((0.0, 1.0), t), axis=1) >= s.rho_max)]
    assert t_cross <= res.t_decide[0] < np.log(2)  # decided at the first step end past rho_max, before the peak


def test_labels_match_the_exact_solution_and_scipy_at_strict_settings():
    """Strict tolerances on states that swing out past rho_max and back, stay inside, or end outside eps_s."""
    system = excursion()
    s = OracleSettings(**STRICT).resolved(system)
    X = np.random.default_rng(3).uniform(-1.2, 1.2, (120, 2))
    X = np.vstack([X, np.stack([np.zeros(11), np.linspace(0.4, 0.9, 11)], 1)])  # peaks 3.0 .. 6.8
    truth = np.array([exact_label(x, s) for x in X])
    keep = truth[:, 1] > 1e-6  # a state on a label threshold has no reliable label
    ours = SimulationOracle(system, s).label(X).labels
    ref = reference_labels(system, X, s, rtol=1e-10, atol=1e-12, dense=True)  # (see reference.py)
    assert 0.2 < truth[keep, 0].mean() < 0.8  # both labels are there
    np.testing.assert_array_equal(ours[keep], truth[keep, 0])
    np.testing.assert_array_equal(ref[keep], truth[keep, 0])


@pytest.mark.slow
def test_case1_agrees_with_scipy_at_strict_settings(systems):
    """The paper's Case I at rtol 1e-10 on both sides (the agreement test runs the oracle at its defaults)."""
    system = systems["case1"]
    s = OracleSettings(rho_max=5.0, eps_s=0.2, t_max=40.0, **STRICT)
    X = np.random.default_rng(8).uniform(-2.5, 2.5, (80, 2))
    ours = SimulationOracle(system, s).label(X).labels
    ref = reference_labels(system, X, SimulationOracle(system, s).settings, rtol=1e-10, atol=1e-12)
    assert 0.1 < ref.mean() < 0.9
    assert np.sum(ours != ref) == 0
