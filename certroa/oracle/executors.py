"""Where oracle chunks run: serially, in a local process pool (`n_jobs`), or on any `concurrent.futures.Executor`.

A Dask cluster is one such executor: `dask.distributed.Client(address).get_executor()` (see `dask_executor`).
Results are always collected in submission order, so they never depend on which worker finished first.
Dask is imported only when `dask_executor` is called (optional extra `certroa[dask]`).
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from typing import Any, Callable, Sequence

from certroa.errors import ConfigError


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


def dask_executor(address: str | None = None, **client_kwargs):
    """`(client, executor)` for a Dask scheduler at `address` (None: a new LocalCluster with `client_kwargs`).

    Keep the client alive while the executor is used; `client.close()` when done.
    """
    try:
        from dask.distributed import Client
    except ImportError:  # pragma: no cover - depends on the environment
        raise ConfigError("Dask is not installed; install the extra: pip install 'certroa[dask]'") from None
    client = Client(address, **client_kwargs) if address else Client(**client_kwargs)
    return client, client.get_executor()


def map_ordered(fn: Callable, items: Sequence[tuple], executor: Executor | None = None,
                progress: bool = False, desc: str = "oracle", weights: Sequence[int] | None = None) -> list[Any]:
    """`[fn(*it) for it in items]`, run on `executor` if given, results in the order of `items`.

    Args:
        fn: a picklable top-level function when `executor` runs in other processes.
        items: argument tuples, one per chunk.
        executor: any `concurrent.futures.Executor`; None runs in this process.
        progress: show a tqdm bar (only when stderr is a terminal).
        weights: bar units per item (e.g. states per chunk); default 1 each.
    """
    weights = list(weights) if weights is not None else [1] * len(items)
    bar = _bar(sum(weights), progress, desc)
    try:
        if executor is None:
            out = []
            for it, w in zip(items, weights, strict=True):
                out.append(fn(*it))
                bar.update(w)
            return out
        futures = [executor.submit(fn, *it) for it in items]
        weight_of = dict(zip(futures, weights, strict=True))
        for fut in as_completed(futures):
            bar.update(weight_of[fut])
        return [f.result() for f in futures]
    finally:
        bar.close()


def _bar(total: int, progress: bool, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="state", disable=not (progress and sys.stderr.isatty()))
