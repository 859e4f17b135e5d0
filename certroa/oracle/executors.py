"""Where oracle chunks run: serially, in a local process pool (`n_jobs`), or on any `concurrent.futures.Executor`.

A Dask cluster is one such executor: `dask.distributed.Client(address).get_executor()` (see `dask_executor`).
The ordered map and the Dask executor live in `certroa.executors` (the one executor abstraction, shared with the
verifier); this module adds the oracle's local process pool.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor

from certroa.errors import ConfigError
from certroa.executors import dask_executor, map_ordered

__all__ = ["resolve_n_jobs", "process_pool", "dask_executor", "map_ordered"]


def resolve_n_jobs(n_jobs: int) -> int:
    """`n_jobs` >= 1 as given; -1 means every CPU core."""
    if n_jobs == -1:
        return os.cpu_count() or 1
    if not isinstance(n_jobs, int) or n_jobs < 1:
        raise ConfigError(f"n_jobs must be a positive integer or -1 (all cores), got {n_jobs!r}")
    return n_jobs


def process_pool(n_jobs: int) -> ProcessPoolExecutor:
    """A local pool of `n_jobs` spawned processes (spawn: safe with torch and casadi, unlike fork)."""
    return ProcessPoolExecutor(max_workers=n_jobs, mp_context=multiprocessing.get_context("spawn"))
