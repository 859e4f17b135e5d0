"""Results never depend on chunking, worker count, executor or completion order."""

import numpy as np
import pytest

from certroa.oracle import SimulationOracle


@pytest.fixture(scope="module")
def states(systems):
    s = systems["case2"]
    return np.random.default_rng(3).uniform(-0.8, 0.8, size=(60, s.n))


@pytest.fixture(scope="module")
def baseline(systems, safe_regions, states):
    return SimulationOracle(systems["case2"], chunk_size=4096).label(states, safe_region=safe_regions["case2"],
                                                                     n_traj=3)


def _same(a, b):
    assert np.array_equal(a.labels, b.labels)
    assert np.array_equal(a.reasons, b.reasons)
    assert np.array_equal(a.t_decide, b.t_decide)  # bitwise: each trajectory is integrated on its own
    assert np.array_equal(a.inherited, b.inherited) and np.array_equal(a.inherited_from, b.inherited_from)
    assert a.queries == b.queries == 60


@pytest.mark.slow
def test_chunking(systems, safe_regions, states, baseline):
    assert 0 < baseline.labels.mean() < 1
    for chunk in (3, 23):
        _same(baseline, SimulationOracle(systems["case2"], chunk_size=chunk).label(
            states, safe_region=safe_regions["case2"], n_traj=3))


@pytest.mark.slow
def test_process_pool(systems, safe_regions, states, baseline):
    with SimulationOracle(systems["case2"], n_jobs=2, chunk_size=9) as oracle:
        _same(baseline, oracle.label(states, safe_region=safe_regions["case2"], n_traj=3))


@pytest.mark.slow
def test_dask_local_cluster(systems, safe_regions, states, baseline):
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            oracle = SimulationOracle(systems["case2"], executor=client.get_executor(), chunk_size=13)
            _same(baseline, oracle.label(states, safe_region=safe_regions["case2"], n_traj=3))
