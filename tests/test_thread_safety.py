"""Work spread over threads of one process: `single_threaded` blocks in worker threads leave the caller's count,
`shared_value` unpickles a key once, and systems unpickled and taped in several threads at once agree with the
original (the verifier's pieces run on a thread pool; CI once lost a worker process in that test)."""

import pickle
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import casadi as ca
import numpy as np
import torch

from certroa import executors
from certroa.systems import generic
from certroa.threads import single_threaded


def test_blocks_in_worker_threads_hold_their_own_thread_at_one_and_leave_the_callers_count():
    # torch's count is per thread (OpenMP): each piece's block sets its own thread, never the caller's
    old = torch.get_num_threads()
    torch.set_num_threads(2)
    start = threading.Barrier(2)

    def piece(_):
        with single_threaded():
            start.wait(10)  # the two blocks overlap
            return torch.get_num_threads()

    try:
        with ThreadPoolExecutor(2) as pool:
            inside = list(pool.map(piece, range(2)))
        assert inside == [1, 1]
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(old)


class _SlowToUnpickle:
    """Unpickling sleeps (the GIL is released meanwhile, as in CasADi's deserialisation)."""

    def __init__(self, value):
        self.value = value

    def __setstate__(self, state):
        time.sleep(0.05)
        self.__dict__.update(state)


def test_shared_value_unpickles_a_key_once_for_threads_asking_at_once():
    blob = pickle.dumps(_SlowToUnpickle(np.arange(5.0)))
    key = "test-thread-safety-key"
    start = threading.Barrier(6)

    def ask(_):
        start.wait(10)
        return executors.shared_value(key, blob)

    with ThreadPoolExecutor(6) as pool:
        got = list(pool.map(ask, range(6)))
    assert all(g is got[0] for g in got)  # one object: one unpickling
    assert np.array_equal(got[0].value, np.arange(5.0))


def test_systems_unpickled_and_taped_in_threads_at_once_agree_with_the_original():
    s = generic(lambda x: ca.vertcat(-x[0] + ca.sin(x[1]) ** 2, -x[1] + x[0] * x[1] ** 3), 2, name="threads2")
    blob = pickle.dumps(s)
    lo = np.array([[-0.3, -0.2], [0.1, 0.4]])
    hi = lo + 0.05
    want = s.hessian_interval(lo, hi)
    start = threading.Barrier(4)

    def build(_):
        start.wait(10)
        t = pickle.loads(blob)  # each thread its own copy: tapes and derivatives built at the same moment
        return t.hessian_interval(lo, hi)

    for _ in range(5):
        with ThreadPoolExecutor(4) as pool:
            for a, b in pool.map(build, range(4)):
                assert np.array_equal(a, want[0]) and np.array_equal(b, want[1])


def test_a_candidates_lie_bounds_built_in_threads_at_once_agree_with_one_thread():
    from certroa.certificates import QuadraticCandidate

    s = generic(lambda x: ca.vertcat(-x[0] + x[1] ** 2, -x[1] - x[0] ** 3), 2, name="threads_lie")
    lo = np.array([[-0.3, -0.2], [0.1, 0.4], [0.5, -0.6]])
    hi = lo + 0.1
    P = np.array([[2.0, 0.3], [0.3, 1.0]])
    want = QuadraticCandidate(P).lie_upper(s, lo, hi)
    for _ in range(5):
        cand, start = QuadraticCandidate(P), threading.Barrier(4)  # fresh: its tapes are built by the threads

        def lie(_, cand=cand, start=start):
            start.wait(10)
            return cand.lie_upper(s, lo, hi)

        with ThreadPoolExecutor(4) as pool:
            for got in pool.map(lie, range(4)):
                assert np.array_equal(got, want)
