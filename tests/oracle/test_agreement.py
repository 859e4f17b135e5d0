"""Labels agree with an independent tight-tolerance DOP853 reference on 300 random states per paper case."""

import numpy as np
import pytest
from reference import reference_labels, threshold_margin

from certroa.oracle import OracleSettings, SimulationOracle

# A shorter horizon than the T_max rule (140-190 s) keeps the per-point reference affordable in CI; both
# sides get this one settings object, so they label by the same rule.
TEST_SETTINGS = OracleSettings(rho_max=5.0, eps_s=0.2, t_max=40.0)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_labels_agree_with_dop853(systems, case):
    system = systems[case]
    w = system.evaluation.window
    X = np.random.default_rng(7).uniform(-w, w, size=(300, system.n))
    oracle = SimulationOracle(system, TEST_SETTINGS)
    assert oracle.settings.t_max == TEST_SETTINGS.t_max and oracle.settings.eps_s == TEST_SETTINGS.eps_s
    ours = oracle.label(X).labels
    ref = reference_labels(system, X, oracle.settings)
    assert 0.02 < ref.mean() < 0.98, "the sample should hold stable and unstable states"
    bad = np.flatnonzero(ours != ref)
    margins = [threshold_margin(system, X[k], oracle.settings) for k in bad]
    print(f"{case}: {bad.size} disagreements of 300, threshold margins {margins}")
    assert bad.size <= 3
    assert all(m < 1e-3 for m in margins), "a disagreement away from the label thresholds"
