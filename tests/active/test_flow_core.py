"""The expansion grows from the flow certificate (issue #15): the union core puts `flow` first, `core_exit`
searches its boxes, and the readout holds its core and starts every segment in it."""

import numpy as np
import pytest

from certroa.active import GPPosterior, LCBReadout, core_exit
from certroa.active.core_exit import EXIT_GRID, EXIT_REFINE, _grid_exit
from certroa.certificates import sep_neighbourhood
from certroa.certificates.flow.region import FlowCertified
from certroa.pipeline import PipelineConfig
from certroa.pipeline.methods.flow import run_flow
from certroa.pipeline.methods.proposed import CORE_ORDER, choose_core
from certroa.regions import Ball
from certroa.regions.trust import check
from certroa.testing import radial_segments_hold

RES = 2.0**-EXIT_REFINE / EXIT_GRID  # the bisection's resolution in t


def boxes(lo, hi):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    k = len(lo)
    return {"lo": lo, "hi": hi, "t_entry": np.ones(k), "width": np.zeros(k), "target": np.zeros(k, int),
            "family": np.zeros(k, int), "depth": np.zeros(k, int)}


@pytest.fixture(scope="module")
def chain():
    """K = a ball of radius 0.1; a chain of overlapping boxes along +x1 out to 0.5, an isolated box at 0.7-0.8
    (a hand-made set: the readout's rule reads its membership only)."""
    lo = [[0.05 + 0.1 * k, -0.05] for k in range(4)] + [[0.7, -0.05]]
    hi = [[0.2 + 0.1 * k, 0.05] for k in range(4)] + [[0.8, 0.05]]
    return FlowCertified(Ball(0.1, 2, name="K"), boxes(lo, hi), name="flow")


def test_core_exit_follows_the_boxes(chain):
    X = np.array([[0.6, 0.0], [0.9, 0.01], [0.6, 0.3], [-0.5, 0.0]])
    t, found = core_exit(chain, X)
    assert found.all() and chain.contains(X * t[:, None]).all()
    assert abs(t[0] * 0.6 - 0.5) < 0.6 * RES + 1e-12  # the chain's end, not the ball's
    assert 0.7 <= t[1] * 0.9 <= 0.8 + 1e-12  # the isolated box, beyond a gap
    assert abs(np.linalg.norm(t[3] * X[3]) - 0.1) < 0.5 * RES + 1e-12  # no box on this ray: the ball's exit
    rng = np.random.default_rng(0)
    Y = rng.uniform(-1, 1, (400, 2))
    t, found = core_exit(chain, Y)
    assert found.all() and chain.contains(Y * t[:, None]).all()
    t_grid, _ = _grid_exit(chain.contains, Y)  # the plain search over the same set is never much further out
    assert np.all(t >= t_grid - RES - 1e-12)


def test_readout_holds_its_flow_core_and_segments_start_in_it(chain):
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, (600, 2))
    y = np.tanh(4 * (0.7 - np.linalg.norm(X, axis=1)))
    post = GPPosterior.from_data(X, y, 0.5, 0.2, 1e-4)
    ro = LCBReadout(post, chain, 1.0, 3.0, 0.1)
    Z = rng.uniform(-1, 1, (3000, 2))
    inside = chain.contains(Z)
    assert inside.sum() > 30 and ro.contains(Z[inside]).all()
    assert radial_segments_hold(ro, Z) > 50  # rule 6 on the held states outside the core (segments from core_exit)


def test_union_core_puts_the_flow_certificate_first(flow_pendulum):
    assert CORE_ORDER[0] == "flow"
    cfg = PipelineConfig.build(flow_pendulum, progress=False, samples=2000, box_samples=1000)
    flow = run_flow(flow_pendulum, cfg, {"regions": {}}).region
    sep = sep_neighbourhood(flow_pendulum)
    name, core = choose_core(flow_pendulum, {"lqr": sep, "flow": flow})
    assert name == "union(flow,lqr)" and check(core, flow_pendulum).ok
    X = np.random.default_rng(2).uniform(-1, 1, (2000, 2))
    assert np.array_equal(core.contains(X), flow.contains(X) | sep.contains(X))
    out = X[~core.contains(X)]
    if len(out):
        t, found = core_exit(core, out)
        assert core.contains(out[found] * t[found, None]).all()
    name, core = choose_core(flow_pendulum, {"lqr": sep, "flow": FlowCertified(sep, flow.boxes)})  # no record
    assert name == "lqr" and core is sep


def test_boundary_positives_stay_off_the_flow_boxes(chain):
    # D_0's boundary positives sit on K's boundary (deep in the ROA), never at the end of the flow boxes (which
    # reach the ROA's own boundary: positives there make the GP claim unstable states beyond it)
    from certroa.active.initial_data import core_boundary_samples

    B = core_boundary_samples(chain, 400, np.random.default_rng(2))
    assert len(B) > 100 and not chain.index.contains_points(B).any()
    np.testing.assert_allclose(np.linalg.norm(B, axis=1), 0.1, atol=0.01)  # on K's sphere (the bisection's step)
    ball = core_boundary_samples(Ball(0.1, 2, name="K"), 400, np.random.default_rng(2))
    assert len(ball) == 400 and len(B) < len(ball)  # the rays that leave through the chain are dropped


def test_core_samples_of_a_flow_core_in_high_dimension():
    # boxes spread over a 6-D window fill almost none of their bounding box: rejection alone draws nothing, the
    # parts are sampled one by one, and every state returned lies in the core
    from certroa.active.initial_data import core_samples

    rng = np.random.default_rng(0)
    c = rng.uniform(-0.9, 0.9, (50, 6))
    flow = FlowCertified(Ball(0.01, 6, name="K"), boxes(c - 0.005, c + 0.005), name="flow")
    X = core_samples(flow, 30, np.random.default_rng(1))
    assert len(X) >= 16 and flow.contains(X).all()
    assert (np.linalg.norm(X, axis=1) > 0.02).sum() >= 10  # states of the boxes, not only of K
