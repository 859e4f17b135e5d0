"""`cell_pool.classify_on`: pieces as even and as few as the piece size allows, answers equal to one call."""

from concurrent.futures import ThreadPoolExecutor

import casadi as ca
import numpy as np

from certroa.certificates import QuadraticCandidate, VerifierSettings, cell_pool
from certroa.certificates.verifier import classify_cells
from certroa.regions import Ball
from certroa.systems import generic


class _Recording(ThreadPoolExecutor):
    """A thread pool that records the number of cells of every piece submitted to it."""

    def __init__(self, workers):
        super().__init__(workers)
        self.sizes = []

    def submit(self, fn, *args, **kwargs):
        self.sizes.append(len(args[3]))  # (key, payload, c, lo, hi)
        return super().submit(fn, *args, **kwargs)


def test_pieces_are_even_and_answers_equal_one_call():
    s = generic(lambda x: ca.vertcat(-x[0] + x[1] ** 2, -x[1]), 2, name="pool2")
    cand, ex, vs = QuadraticCandidate(np.eye(2)), Ball(0.1, 2), VerifierSettings()
    rng = np.random.default_rng(3)
    centre = rng.uniform(-0.9, 0.9, (10, 2))
    lo, hi = centre - 0.05, centre + 0.05
    ref = classify_cells(s, cand, 0.5, ex, lo, hi, vs)
    job = cell_pool.cell_job(s, cand, ex, vs, None)
    # more pieces than workers come in a multiple of the workers (executors.pieces)
    for workers, piece, sizes in ((2, 4, [2, 3, 3, 2]), (2, 100, [5, 5]), (1, 100, [10]), (3, 2, [2, 1, 2, 2, 1, 2])):
        with _Recording(workers) as pool:
            codes, centres = cell_pool.classify_on(pool, job, 0.5, lo, hi, piece)
        # fixed-size cutting gave [4, 4, 2] and a single piece of 10 for two workers
        assert pool.sizes == sizes
        assert np.array_equal(codes, ref[0]) and np.array_equal(centres, ref[1])
