"""Soundness sweep (slow): a flow region of every shipped case, 10^4 oracle-labelled states drawn from its proven
boxes, none unstable.  Budgets are small (a few hundred boxes per case) so the sweep stays in CI; the benchmark
(`benchmarks/flow.py --soundness 10000`) runs the same sweep on the full default regions."""

import numpy as np
import pytest

import certroa
from certroa.certificates import sep_neighbourhood
from certroa.certificates.flow import FlowSettings, certify_flow
from certroa.oracle import SimulationOracle

CASES = {
    "case1": ("tests/data/neural_case1_R1.npz", [(0, 1)]),
    "case2": ("tests/data/neural_case2_R08.npz", [(0, 2), (1, 3)]),
    "case3": ("sep", [(0, 1)]),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_no_unstable_state_in_proven_boxes(name):
    system = certroa.load_case(name)
    path, slices = CASES[name]
    K = sep_neighbourhood(system) if path == "sep" else certroa.load_region(path)
    window = 0.8 if name != "case3" else 0.3          # Case III: the SEP ellipsoid is small, flows are long
    s = FlowSettings(grid=4, max_depth=3, max_boxes=400, window=window)
    points = np.random.default_rng(1).uniform(-window, window, (40, system.n))
    region = certify_flow(system, K, s, slices=slices, points=points, progress=False)
    assert region.n_boxes > 0
    lo, hi = region.boxes["lo"], region.boxes["hi"]
    rng = np.random.default_rng(2)
    k = rng.integers(0, lo.shape[0], 10_000)
    X = rng.uniform(lo[k], hi[k])
    labels = SimulationOracle(system).label(X, safe_region=K).labels
    assert np.all(labels == 1), f"{int(np.sum(labels == 0))} oracle-unstable states in proven boxes"
