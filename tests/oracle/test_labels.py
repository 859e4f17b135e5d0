"""Label semantics: pole slips, early exits, T_max rule, settings in results, input validation."""

import math

import numpy as np
import pytest
from reference import reference_labels

from certroa.errors import ConfigError, OracleError
from certroa.oracle import OracleSettings, SimulationOracle
from certroa.regions import Ball

# Case II: a frequency kick on unit 1 makes unit 3 slip one pole; the trajectory settles at the equilibrium
# copy with both COI angles shifted by 2*pi*M_3/M_T (||x|| ~ 2.34, well inside rho_max = 5).
POLE_SLIP = [0.0, 0.0, 0.7, 0.0]


def test_pole_slip_to_shifted_sep_is_unstable(systems, safe_regions):
    s = systems["case2"]
    oracle = SimulationOracle(s)
    for safe in (None, safe_regions["case2"]):
        res = oracle.label(np.array([POLE_SLIP]), safe_region=safe)
        assert res.labels[0] == 0 and res.reasons[0] == "horizon"
        assert res.t_decide[0] == oracle.settings.t_max
    # the reference sees the same: it stays in the ball, ends at an equilibrium that is not the SEP
    assert reference_labels(s, [POLE_SLIP], oracle.settings)[0] == 0
    M = np.array([2 * u["H"] for u in s.meta["units"]])
    shift = 2 * math.pi * M[2] / M.sum()
    x_copy = np.array([[shift, shift, 0.0, 0.0]])
    assert np.linalg.norm(s.f(x_copy)) < 1e-9  # it is an equilibrium (f is 2*pi-periodic in angle differences)
    res = oracle.label(x_copy)
    assert res.labels[0] == 0 and res.reasons[0] == "horizon"


@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_early_exit_never_changes_a_label(systems, safe_regions, case):
    s, safe = systems[case], safe_regions[case]
    oracle = SimulationOracle(s)
    w = s.evaluation.window
    rng = np.random.default_rng(11)
    X = rng.uniform(-w, w, size=(400, s.n))
    full = oracle.label(X)
    early = oracle.label(X, safe_region=safe)
    assert np.array_equal(full.labels, early.labels)
    assert (early.reasons == "entered_certified").sum() == (full.reasons == "converged").sum() > 0
    assert set(full.reasons) <= {"diverged", "converged", "horizon"}
    # early exits really are earlier, and land inside the safe region
    ent = early.reasons == "entered_certified"
    assert np.all(early.t_decide[ent] < oracle.settings.t_max)
    assert np.all(safe.contains(X[ent]) | (early.t_decide[ent] > 0))


def test_safe_region_must_be_verified(systems):
    s = systems["case1"]
    with pytest.raises(ConfigError, match="verified"):
        SimulationOracle(s).label(np.zeros((1, 2)) + 0.1, safe_region=Ball(0.1, 2))


def test_t_max_rule_and_settings_in_result(systems):
    for case, expected in (("case1", 142.29), ("case2", 163.50), ("case3", 182.50)):
        s = systems[case]
        st = OracleSettings.paper().resolved(s)
        _, V = np.linalg.eig(s.A)
        rule = math.log(10 * np.linalg.cond(V) * 5.0 / 0.05) / s.slowest_decay_rate
        assert st.t_max == pytest.approx(rule) == pytest.approx(expected, abs=0.01)
    res = SimulationOracle(systems["case1"]).label(np.array([[0.1, 0.0], [3.0, 0.0]]))
    for key in ("rho_max", "eps_s", "t_max", "rtol", "atol"):
        assert key in res.settings
    assert res.settings["t_max"] == pytest.approx(142.29, abs=0.01) and res.queries == 2
    assert OracleSettings(t_max=12.0).resolved(systems["case1"]).t_max == 12.0


def test_divergence_and_start_outside(systems):
    s = systems["case1"]
    res = SimulationOracle(s).label(np.array([[6.0, 0.0], [0.0, 3.0], [0.01, 0.0]]))
    assert res.labels.tolist() == [0, 0, 1]
    assert res.reasons.tolist() == ["diverged", "diverged", "converged"]
    assert res.t_decide[0] == 0.0 and 0 < res.t_decide[1] < res.t_decide[2]


def test_bad_inputs_are_rejected(systems):
    o = SimulationOracle(systems["case1"], OracleSettings(t_max=5.0))
    with pytest.raises(ConfigError, match=r"\(m, 2\)"):
        o.label(np.zeros((3, 3)))
    with pytest.raises(ConfigError, match="NaN"):
        o.label(np.array([[np.nan, 0.0]]))
    with pytest.raises(ConfigError, match="eps_s"):
        OracleSettings(eps_s=6.0)
    with pytest.raises(ConfigError, match="unknown"):
        OracleSettings.from_table({"rho": 1.0})


def test_integration_failure_is_a_clear_error(systems):
    with pytest.raises(OracleError, match="max_steps"):
        SimulationOracle(systems["case2"], OracleSettings(max_steps=5)).label(np.array([[0.1, 0.0, 0.0, 0.0]]))
