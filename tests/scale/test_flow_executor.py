"""The flow certifier's boxes on the run's executor (`cell_pool.integrate_on`): the serial boxes on a Dask
LocalCluster, pieces sized by the workers, and inputs shared once per worker (`certroa.executors.sharing`)."""

import hashlib
import pickle
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import certroa
from certroa import executors
from certroa.certificates import sep_neighbourhood
from certroa.certificates.flow import FlowSettings, certify_flow, make_step
from certroa.executors import LOCAL, executor_workers, open_executor, pieces, shared_value, sharing

#: smoke size: case1's six slices, two halvings, 250 boxes
SETTINGS = FlowSettings(grid=8, max_depth=2, off_plane=1e-3, t_max=40.0, max_boxes=250)


@pytest.fixture(scope="module")
def cluster():
    """Two single-threaded in-process workers: every piece's inputs still go through `sharing`'s pickled path."""
    with open_executor("dask", workers=2, processes=False) as handle:
        yield handle


@pytest.mark.slow
def test_flow_boxes_on_a_cluster_equal_the_serial_run(cluster):
    s = certroa.load_case("case1")
    K = sep_neighbourhood(s)
    step = make_step(s, SETTINGS.resolve(s))  # built once (the tapes): both runs integrate with the same step
    serial = certify_flow(s, K, SETTINGS, slices="all", progress=False, step=step)
    dist = certify_flow(s, K, SETTINGS.replace(chunk=50), slices="all", progress=False, executor=cluster.executor,
                        step=step)
    assert serial.n_boxes > 10 and serial.evidence["stats"]["rounds"] >= 2  # chained rounds, real work
    for key in ("lo", "hi", "t_entry", "width", "target", "family", "depth"):
        assert np.array_equal(serial.boxes[key], dist.boxes[key]), key
    assert serial.evidence["stats"] == dist.evidence["stats"]
    assert serial.evidence["settings"]["chunk"] != dist.evidence["settings"]["chunk"]


def test_pieces_cover_in_order_and_respect_both_bounds():
    for m, workers, largest, smallest in [(1000, 2, 300, 32), (10, 4, 2048, 32), (100, 4, 2048, 32), (7, 1, 3, 1)]:
        cuts = pieces(m, workers, largest, smallest)
        assert cuts[0][0] == 0 and cuts[-1][1] == m
        assert all(a1 == b0 for (_, a1), (b0, _) in zip(cuts[:-1], cuts[1:], strict=True))
        sizes = [b - a for a, b in cuts]
        assert max(sizes) <= largest and max(sizes) - min(sizes) <= 1
    assert len(pieces(100, 4, 2048, 32)) == 3          # one per worker only while a piece keeps 32 items
    assert len(pieces(10, 4, 2048, 32)) == 1
    assert len(pieces(1000, 2, 300, 32)) == 4          # the largest size rules over the worker count
    assert pieces(0, 2, 10) == []
    # more pieces than workers: a multiple of the workers, while pieces keep `smallest` items
    assert [b - a for a, b in pieces(40000, 2, 8192)] == [6667, 6666, 6667, 6667, 6666, 6667]
    assert len(pieces(5000, 3, 1000)) == 6 and len(pieces(5000, 1, 1000)) == 5
    assert len(pieces(100, 2, 30, 30)) == 4 and len(pieces(90, 2, 30, 30)) == 3  # 4 pieces of 22 are too small


def test_sharing_passes_values_in_process_and_pickles_them_once_elsewhere(cluster):
    value = {"a": np.arange(5.0)}
    with ThreadPoolExecutor(2) as pool, sharing(pool) as share:
        key, payload = share(value)
        assert key == LOCAL and payload is value and shared_value(key, payload) is value
    with sharing(cluster.executor) as share:
        key, payload = share(value)
        blob = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
        assert key == hashlib.sha256(blob).hexdigest()
        got = cluster.executor.submit(shared_value, key, payload).result()
        assert np.array_equal(got["a"], value["a"])
    assert executor_workers(cluster.executor) == 2 and executor_workers(None) == 1


def test_worker_cache_unpickles_once_and_stays_bounded(monkeypatch):
    monkeypatch.setattr(executors, "_SHARED", type(executors._SHARED)())
    refs = []
    for k in range(executors.SHARED_CACHE + 2):
        blob = pickle.dumps([k])
        refs.append((hashlib.sha256(blob).hexdigest(), blob))
    first = shared_value(*refs[0])
    assert shared_value(*refs[0]) is first            # a second piece reuses the unpickled value
    for ref in refs[1:]:
        shared_value(*ref)
    assert len(executors._SHARED) == executors.SHARED_CACHE and refs[0][0] not in executors._SHARED


class _PicklingExecutor(ThreadPoolExecutor):
    """Runs in this process but sends every task through pickle, as a process pool would; counts the tasks."""

    def __init__(self):
        super().__init__(1)
        self.tasks = 0

    def submit(self, fn, *args, **kwargs):
        self.tasks += 1
        fn, args = pickle.loads(pickle.dumps((fn, args)))
        return super().submit(fn, *args, **kwargs)


def test_oracle_chunks_carry_one_shared_copy_of_the_oracle(monkeypatch):
    from certroa.oracle import SimulationOracle

    monkeypatch.setattr(executors, "_SHARED", type(executors._SHARED)())
    s = certroa.load_case("case1")
    X = np.random.default_rng(3).uniform(-1.0, 1.0, (40, s.n))
    ex = _PicklingExecutor()
    monkeypatch.setattr(executors, "ThreadPoolExecutor", type("NotThis", (), {}))  # take the pickled path
    try:
        got = SimulationOracle(s, executor=ex, n_jobs=4).label(X)
    finally:
        ex.shutdown()
    ref = SimulationOracle(s).label(X)
    assert ex.tasks == 4 and np.array_equal(got.labels, ref.labels) and np.array_equal(got.reasons, ref.reasons)
    assert len(executors._SHARED) == 1                 # four chunks, one unpickled oracle
