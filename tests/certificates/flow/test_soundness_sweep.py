"""Soundness sweep (slow): a flow region of every shipped case, 10^4 oracle-labelled states drawn from its proven
boxes, none unstable.  Budgets are small (a few hundred boxes per case; under CERTROA_SMOKE=1 fewer boxes and 2000
states) so the sweep stays in CI; the benchmark (`benchmarks/flow.py --soundness 10000`) runs the same sweep on the
full default regions.  Case III flows into the SEP ellipsoid (radius about 0.004), so its window is small."""

import os

import numpy as np
import pytest
from proven import proven

import certroa
from certroa.certificates.flow import FlowSettings, certify_flow
from certroa.oracle import SimulationOracle

SMOKE = os.environ.get("CERTROA_SMOKE") == "1"
CASES = {
    "case1": ("neural_case1_R1", [(0, 1)]),
    "case2": ("sep", [(0, 2), (1, 3)]),
    "case3": ("sep", [(0, 1)]),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_no_unstable_state_in_proven_boxes(name):
    system = certroa.load_case(name)
    path, slices = CASES[name]
    K = proven(name, path)
    window = 0.8 if name != "case3" else 0.05         # Case III: the SEP ellipsoid is small, flows are long
    s = FlowSettings(grid=4, max_depth=3, max_boxes=150 if SMOKE else 400, window=window, width_limit=0.5,
                     domain=5.0)
    points = np.random.default_rng(1).uniform(-window, window, (20 if SMOKE else 40, system.n))
    region = certify_flow(system, K, s, slices=slices, points=points, progress=False)
    assert region.n_boxes > 0
    lo, hi = region.boxes["lo"], region.boxes["hi"]
    rng = np.random.default_rng(2)
    k = rng.integers(0, lo.shape[0], 2000 if SMOKE else 10_000)
    X = rng.uniform(lo[k], hi[k])
    labels = SimulationOracle(system).label(X, safe_region=K).labels
    assert np.all(labels == 1), f"{int(np.sum(labels == 0))} oracle-unstable states in proven boxes"
