"""The executor abstraction (`certroa.executors`): the spec of `--executor`, clear errors, ordered results, and
the same verdicts and labels on a Dask LocalCluster as in the serial run."""

import pickle
import sys

import numpy as np
import pytest

import certroa
from certroa.certificates import certify_quadratic, lqr_matrix, sep_neighbourhood
from certroa.certificates.quadratic import QuadraticCandidate
from certroa.certificates.verifier import verify_level
from certroa.errors import ConfigError, DependencyError
from certroa.executors import ExecutorHandle, map_ordered, open_executor, parse_executor
from certroa.oracle import SimulationOracle
from certroa.settings import VerifierSettings


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of 2 single-threaded workers in this process (processes=False: quick to start on CI);
    every task is still pickled on its way to a worker, as on a real cluster."""
    with open_executor("dask", workers=2, processes=False) as handle:
        yield handle


def test_spec_is_read_and_mistakes_are_named():
    assert parse_executor(None) == ("serial", None)
    assert parse_executor("dask") == ("dask", None)
    assert parse_executor("dask=tcp://10.0.0.5:8786") == ("dask", "tcp://10.0.0.5:8786")
    for bad in ("ray", "serial=x", "dask="):
        with pytest.raises(ConfigError, match="executor"):
            parse_executor(bad)
    with pytest.raises(ConfigError, match="needs --executor dask"):
        with open_executor("serial", workers=2):
            pass
    with open_executor("serial") as h:
        assert h == ExecutorHandle(None, 1, "serial")


def test_unreachable_scheduler_is_a_config_error():
    from certroa.executors import dask_executor

    with pytest.raises(ConfigError, match="no Dask scheduler answers at 'tcp://127.0.0.1:9'"):
        dask_executor("tcp://127.0.0.1:9", timeout=1)


def test_missing_dask_is_a_dependency_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import then raises ImportError
    with pytest.raises(DependencyError, match=r"certroa\[dask\]"):
        with open_executor("dask", workers=1):
            pass


def test_results_come_back_in_submission_order(cluster):
    items = [(i,) for i in range(20)]
    assert map_ordered(_square, items, cluster.executor) == [i * i for i in range(20)]
    assert cluster.workers == 2


def _square(i):
    return i * i


def test_system_pickles_with_the_same_numbers():
    s = certroa.load_case("case2")
    t = pickle.loads(pickle.dumps(s))
    X = np.random.default_rng(0).uniform(-0.5, 0.5, (40, s.n))
    assert t.fingerprint == s.fingerprint and t.n == s.n and t.name == s.name
    assert np.array_equal(t.f(X), s.f(X)) and np.array_equal(t.jacobian(X), s.jacobian(X))
    for a, b in zip(t.hessian_interval(X - 0.01, X + 0.01), s.hessian_interval(X - 0.01, X + 0.01), strict=True):
        assert np.array_equal(a, b)


def _verdict_facts(v):
    return (v.status, v.c, v.reason, v.n_cells, v.n_proven, v.n_proven_direct, v.n_outside, v.n_excluded,
            v.n_unresolved, v.depth_reached, v.counterexamples.tolist())


@pytest.mark.parametrize("level", [0.18, 0.3])  # proven, refuted (Case I's largest LQR level found is ~0.2)
def test_verifier_cells_on_a_cluster_give_the_serial_verdict(cluster, level):
    s = certroa.load_case("case1")
    cand, ex = QuadraticCandidate(lqr_matrix(s, "lyap")), sep_neighbourhood(s)
    vs = VerifierSettings(max_cells=20_000, batch=2_000)
    serial = verify_level(s, cand, level, exclude=ex, settings=vs)
    dist = verify_level(s, cand, level, exclude=ex, settings=vs, executor=cluster.executor, piece_cells=7)
    assert _verdict_facts(dist) == _verdict_facts(serial)
    assert serial.n_cells > 3 * 7  # the batches really were cut into several pieces


def test_certificate_and_labels_on_a_cluster_equal_the_serial_run(cluster):
    s = certroa.load_case("case1")
    P = lqr_matrix(s, "lyap")
    kw = dict(max_cells=20_000, rel_tol=0.25, bracket_samples=2_000)
    a = certify_quadratic(s, P, **kw)
    b = certify_quadratic(s, P, executor=cluster.executor, **kw)
    assert a.c == b.c and a.status == b.status == "verified"
    assert [h[:2] for h in a.evidence["history"]] == [h[:2] for h in b.evidence["history"]]
    assert a.proof.digest() == b.proof.digest()
    X = np.random.default_rng(1).uniform(-1.5, 1.5, (24, s.n))
    one = SimulationOracle(s).label(X, safe_region=a, n_traj=2)
    two = SimulationOracle(s, executor=cluster.executor, n_jobs=cluster.workers).label(X, safe_region=b, n_traj=2)
    assert np.array_equal(one.labels, two.labels) and np.array_equal(one.reasons, two.reasons)
    assert np.array_equal(one.inherited, two.inherited)
    assert 0 < one.labels.mean() < 1


def test_a_run_on_a_cluster_writes_the_serial_results(cluster, tmp_path):
    from certroa.pipeline import PipelineConfig, results, run_pipeline

    s = certroa.load_case("case1")
    config = PipelineConfig.build(s, smoke=True, methods="lqr", truth=True, truth_grid=11, truth_box=40,
                                  samples=2000, grid=0, box_samples=300, figures=False, progress=False)
    a = run_pipeline(s, tmp_path / "serial", config)
    b = run_pipeline(s, tmp_path / "dask", config, executor=cluster)
    assert b["timings"]["executor"] == {"spec": "dask", "workers": 2}
    assert a["methods"]["lqr"]["status"] == "verified"
    assert results.comparable(a) == results.comparable(b)
