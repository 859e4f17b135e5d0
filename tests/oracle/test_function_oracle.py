"""`FunctionOracle`: an external simulator behind the same interface gives the same labels."""

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from certroa.errors import OracleError
from certroa.oracle import FunctionOracle, OracleSettings, SimulationOracle, label_trajectory

SETTINGS = OracleSettings(rho_max=5.0, eps_s=0.2, t_max=40.0)


def _simulator(system):
    F = ca.Function("f", [system.x_sym], [system.f_expr])

    def left(t, x):
        return np.linalg.norm(x) - SETTINGS.rho_max

    left.terminal = True

    def simulate(x0):
        sol = solve_ivp(lambda t, x: np.asarray(F(x)).ravel(), (0, SETTINGS.t_max), x0, rtol=1e-9, atol=1e-11,
                        events=left)
        return sol.t, sol.y.T

    return simulate


@pytest.mark.slow
def test_function_oracle_matches_simulation_oracle(systems, safe_regions):
    s = systems["case1"]
    X = np.random.default_rng(4).uniform(-1, 1, size=(30, 2)) * [1.0, 1.5]
    ext = FunctionOracle(_simulator(s), n=2, settings=SETTINGS).label(X, safe_region=safe_regions["case1"], n_traj=4)
    sim = SimulationOracle(s, SETTINGS).label(X, safe_region=safe_regions["case1"])
    assert 0 < sim.labels.mean() < 1
    assert np.array_equal(ext.labels, sim.labels)
    assert np.array_equal(ext.reasons, sim.reasons)
    assert ext.queries == 30 and ext.settings["oracle"] == "function"
    # every stable run not decided at its start (x0 already in the safe region) gives inherited points
    assert set(np.unique(ext.inherited_from)) == set(np.flatnonzero((ext.labels == 1) & (ext.t_decide > 0)))
    assert np.all(SimulationOracle(s, SETTINGS).label(ext.inherited).labels == 1)


def test_bare_labels_and_errors():
    ora = FunctionOracle(lambda x: bool(x[0] < 0.5), n=1, settings=SETTINGS)
    res = ora.label(np.array([[0.1], [0.9]]))
    assert res.labels.tolist() == [1, 0] and res.reasons.tolist() == ["external", "external"]
    short = FunctionOracle(lambda x: (np.array([0.0, 1.0]), np.array([x, x])), n=1, settings=SETTINGS)
    with pytest.raises(OracleError, match="before T_max"):
        short.label(np.array([[0.1]]))
    with pytest.raises(OracleError, match="return"):
        FunctionOracle(lambda x: "yes", n=1, settings=SETTINGS).label(np.array([[0.1]]))


def test_label_trajectory_rule():
    t = np.linspace(0, 40, 5)
    assert label_trajectory(t, np.c_[[1.0, 0.5, 0.2, 0.1, 0.01]], SETTINGS)[:2] == (1, "converged")
    assert label_trajectory(t, np.c_[[1.0, 6.0, 0.2, 0.1, 0.01]], SETTINGS)[:3] == (0, "diverged", 10.0)
    # settles away from the SEP inside the ball (a shifted equilibrium): unstable, never "converged"
    assert label_trajectory(t, np.c_[[1.0, 2.0, 2.3, 2.3, 2.3]], SETTINGS)[:2] == (0, "horizon")
