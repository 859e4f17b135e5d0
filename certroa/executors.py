"""Where independent pieces of work run: in this process, or on any `concurrent.futures.Executor` (a Dask cluster).

The one executor abstraction of certroa.  Every stage that batches work (the oracle's chunks of initial states, the
verifier's batches of cells) hands its pieces to `map_ordered`, which runs them here when no executor is given and
otherwise submits them all and collects the results *in submission order*, so a result never depends on which
worker finished first, nor on the number of workers.

    with open_executor("dask", workers=2) as h:           # LocalCluster of 2 workers; h.executor None: serial
        oracle = SimulationOracle(system, executor=h.executor, n_jobs=h.workers)
        certify_quadratic(system, P, executor=h.executor)

`open_executor(spec)` reads `certroa run --executor`: `serial` (default, no executor), `dask` (a new
`distributed.LocalCluster` of `workers` single-threaded workers) or `dask=ADDRESS` (an existing scheduler, e.g.
`tcp://10.0.0.5:8786`).  Dask is imported only here and only when asked for (optional extra `certroa[dask]`); a
missing install is a DependencyError, an unreachable scheduler a ConfigError, both saying what to do.

Large inputs every piece needs (a system, a validated step of 28 MB at n = 18) travel once per worker, not once
per piece: `sharing(executor)` pickles a value once, broadcasts it to a Dask cluster's workers (`Client.scatter`)
and hands the pieces a `(key, payload)` reference that `shared_value` unpickles once per worker process (a small
cache keyed by the SHA-256 of the bytes); on a thread pool or in this process the value itself is passed.

    with sharing(executor) as share:
        ref = share(step)                                    # (key, payload): two plain task arguments
        map_ordered(work, [(*ref, lo[a:b]) for a, b in pieces(m, executor_workers(executor), 2048)], executor)
    def work(key, payload, lo): step = shared_value(key, payload); ...

Why no library: `concurrent.futures` is the interface (Dask's `Client.get_executor()` implements it); what is added
is the ordered collection with a progress bar, the spec of the command line, and the once-per-worker inputs
(`Client.scatter` is Dask's; a process pool has none, so there the bytes go with each piece).
"""

from __future__ import annotations

import hashlib
import math
import pickle
import sys
import threading
from collections import OrderedDict
from concurrent.futures import Executor, ThreadPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence

from certroa.errors import ConfigError, DependencyError

#: seconds to wait for a Dask scheduler given by address before saying it cannot be reached
CONNECT_TIMEOUT_S = 10

#: values a worker process keeps unpickled (`shared_value`): a call's constant input and the current round's
SHARED_CACHE = 4

#: key of a reference whose payload is the value itself (no pickling: this process, or a thread pool)
LOCAL = "local"

#: glibc malloc settings of a LocalCluster's worker processes.  Dask sets `MALLOC_TRIM_THRESHOLD_=65536` before it
#: spawns a worker (`distributed.nanny.pre-spawn-environ`, to hand freed memory back to the OS), and setting any
#: of these variables switches glibc's dynamic mmap threshold off: every array above 128 KiB is then mapped and
#: page-faulted afresh, so the memory-bound numpy parts of the flow step and the oracle run about 2x slower in a
#: worker than in the caller (ieee39, 1024 flow boxes: 15.3 s and 1.69M minor page faults in a worker against
#: 8.6 s and 29k here; with these values 10.1 s and 44k; benchmarks/results/scale_out.md, session 8).  Arrays up to
#: glibc's largest mmap threshold (32 MiB) come from the heap again, and the heap is trimmed above 128 MiB free.
WORKER_MALLOC = {"MALLOC_MMAP_THRESHOLD_": str(32 * 1024 * 1024), "MALLOC_TRIM_THRESHOLD_": str(128 * 1024 * 1024)}


def parse_executor(spec: str | None) -> tuple[str, str | None]:
    """`("serial", None)`, `("dask", None)` or `("dask", address)` from `serial`, `dask`, `dask=ADDRESS`."""
    text = (spec or "serial").strip()
    kind, eq, address = text.partition("=")
    kind = kind.strip().lower()
    if kind not in ("serial", "dask") or (kind == "serial" and address):
        raise ConfigError(f"--executor {text!r}: give serial, dask (a local cluster) or dask=ADDRESS "
                          "(a running scheduler, e.g. dask=tcp://10.0.0.5:8786)")
    if kind == "dask" and eq and not address.strip():
        raise ConfigError("--executor dask=: the scheduler address is empty (e.g. dask=tcp://10.0.0.5:8786)")
    return kind, (address.strip() or None) if kind == "dask" else None


def dask_executor(address: str | None = None, **client_kwargs):
    """`(client, executor)` for a Dask scheduler at `address` (None: a new LocalCluster with `client_kwargs`).

    Keep the client alive while the executor is used; `client.close()` when done.
    Raises:
        DependencyError: dask[distributed] is not installed.
        ConfigError: no scheduler answers at `address` within `CONNECT_TIMEOUT_S`.
    """
    try:
        from dask.distributed import Client
    except ImportError:
        raise DependencyError("Dask is not installed; install the extra: pip install 'certroa[dask]' "
                              "(or run without --executor dask)") from None
    if address:
        try:
            client = Client(address, timeout=client_kwargs.pop("timeout", CONNECT_TIMEOUT_S), **client_kwargs)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError(f"no Dask scheduler answers at {address!r} ({type(exc).__name__}: {exc}); start one "
                              "(`dask scheduler`, then `dask worker ADDRESS`) or use --executor dask for a local "
                              "cluster") from None
    else:
        import dask

        # read by each Nanny when it is created, and used for every (re)start of its worker (WORKER_MALLOC)
        with dask.config.set({f"distributed.nanny.pre-spawn-environ.{k}": v for k, v in WORKER_MALLOC.items()}):
            client = Client(**client_kwargs)
    return client, client.get_executor()


@dataclass(frozen=True)
class ExecutorHandle:
    """What `open_executor` yields: `executor` (None: this process), `workers` (threads of the cluster's workers, to
    cut work into at least that many pieces), `spec` (as given, for results and logs)."""

    executor: Executor | None
    workers: int
    spec: str


@contextmanager
def open_executor(spec: str | None = "serial", workers: int | None = None,
                  processes: bool = True) -> Iterator[ExecutorHandle]:
    """The executor named by `spec` (see `parse_executor`) for the duration of a `with` block.

    Args:
        spec: `serial`, `dask` or `dask=ADDRESS`.
        workers: workers of a new LocalCluster (default: one per CPU core); refused with an address (the
            cluster there has its own).
        processes: LocalCluster workers as processes (True, real parallelism) or threads in this process.
    """
    kind, address = parse_executor(spec)
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"--workers must be a positive integer, got {workers!r}")
    if kind == "serial":
        if workers is not None and workers > 1:
            raise ConfigError("--workers needs --executor dask (the serial run has one worker)")
        yield ExecutorHandle(None, 1, "serial")
        return
    if address and workers is not None:
        raise ConfigError("--workers sizes a local cluster; a scheduler at an address has its own workers")
    kwargs = {}
    if not address:
        kwargs = {"threads_per_worker": 1, "processes": processes, "dashboard_address": None}
        if workers is not None:
            kwargs["n_workers"] = workers
    client, executor = dask_executor(address, **kwargs)
    try:
        yield ExecutorHandle(executor, max(1, sum(client.nthreads().values())), spec or "dask")
    finally:
        client.close()


def map_ordered(fn: Callable, items: Sequence[tuple], executor: Executor | None = None,
                progress: bool = False, desc: str = "oracle", weights: Sequence[int] | None = None,
                unit: str = "state", bar=None) -> list[Any]:
    """`[fn(*it) for it in items]`, run on `executor` if given, results in the order of `items`.

    Args:
        fn: a picklable top-level function when `executor` runs in other processes.
        items: argument tuples, one per piece of work.
        executor: any `concurrent.futures.Executor`; None runs in this process.
        progress: show a tqdm bar (only when stderr is a terminal).
        weights: bar units per item (e.g. states per chunk); default 1 each.
        bar: an open tqdm bar of the caller to advance instead of a new one (left open).
    """
    weights = list(weights) if weights is not None else [1] * len(items)
    own = bar is None
    bar = _bar(sum(weights), progress, desc, unit) if own else bar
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
        if own:
            bar.close()


def executor_workers(executor: Executor | None) -> int:
    """Tasks `executor` runs at once: a Dask cluster's worker threads, a pool's `max_workers`, 1 for None."""
    if executor is None:
        return 1
    client = getattr(executor, "_client", None)  # distributed.cfexecutor.ClientExecutor
    if client is not None and hasattr(client, "nthreads"):
        return max(1, sum(client.nthreads().values()))
    return max(1, int(getattr(executor, "_max_workers", 1) or 1))


def pieces(m: int, workers: int, largest: int, smallest: int = 1) -> list[tuple[int, int]]:
    """`[(a, b), ...]` cutting `range(m)` into contiguous pieces for `workers`: at most `largest` items each, and
    at least one piece per worker while pieces keep `smallest` items (below that the per-task overhead would
    dominate: `benchmarks/scale_out.py --parts overhead`); sizes differ by at most one.  More pieces than workers
    come in a multiple of `workers` (while pieces keep `smallest` items), so that no worker is left with one
    piece more than the others: 40 000 oracle states in pieces of at most 8 192 for two workers are six pieces
    of 6 667, not five of 8 000 (three on one worker, two on the other: at most 1.67x instead of 2x)."""
    if m <= 0:
        return []
    w, small = max(1, workers), max(1, smallest)
    count = max(math.ceil(m / max(1, largest)), min(w, m // small), 1)
    if count > w > 1 and m // (math.ceil(count / w) * w) >= small:
        count = math.ceil(count / w) * w
    edges = [round(k * m / count) for k in range(count + 1)]
    return [(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]


@contextmanager
def sharing(executor: Executor | None) -> Iterator[Callable[[Any], tuple[str, Any]]]:
    """`share(value) -> (key, payload)`: a reference to `value` for the pieces of work run on `executor` inside
    the block (module docstring); `shared_value(key, payload)` returns the value on the worker.

    In this process and on a `ThreadPoolExecutor` the payload is the value itself (`key` LOCAL); elsewhere it
    is the value pickled once (`key` its SHA-256), broadcast to a Dask cluster's workers (the payload is then a
    Dask future, which Dask replaces by the bytes when a task runs; released when the block ends), or, on any
    other executor, the bytes themselves.  `share.pickled(key, blob)` shares bytes pickled by the caller.
    """
    direct = executor is None or isinstance(executor, ThreadPoolExecutor)
    client = getattr(executor, "_client", None)
    futures = []

    def pickled(key: str, blob: bytes) -> tuple[str, Any]:
        if client is not None and hasattr(client, "scatter"):
            fut = client.scatter(blob, broadcast=True, hash=False)
            futures.append(fut)
            return key, fut
        return key, blob

    def share(value) -> tuple[str, Any]:
        if direct:
            return LOCAL, value
        blob = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
        return pickled(hashlib.sha256(blob).hexdigest(), blob)

    share.pickled = pickled
    share.direct = direct
    try:
        yield share
    finally:
        for fut in futures:
            fut.release()


#: worker-side cache of `shared_value`: key -> value, least recently used dropped first
_SHARED: OrderedDict[str, Any] = OrderedDict()
_SHARED_LOCK = threading.Lock()  # threads of one worker process (a Dask worker with several threads) share it
_UNPICKLE_LOCK = threading.Lock()  # one unpickling at a time in a process (`shared_value`)


def shared_value(key: str, payload: Any) -> Any:
    """The value of a `sharing` reference, on the worker: unpickled on its first use in this process only.

    Threads of one process (a `ThreadPoolExecutor`, a Dask worker with several threads) that ask for the same
    key at once get the one object: the unpickling happens under `_UNPICKLE_LOCK`, so two threads never build
    CasADi objects at the same time (CasADi releases the GIL and its expression graph's reference counts are
    not atomic: concurrent builds can corrupt them) and the work is done once."""
    if key == LOCAL:
        return payload
    with _SHARED_LOCK:
        if key in _SHARED:
            _SHARED.move_to_end(key)
            return _SHARED[key]
    with _UNPICKLE_LOCK:
        with _SHARED_LOCK:  # another thread may have unpickled it while this one waited
            if key in _SHARED:
                _SHARED.move_to_end(key)
                return _SHARED[key]
        value = pickle.loads(payload)
        with _SHARED_LOCK:
            _SHARED[key] = value
            while len(_SHARED) > SHARED_CACHE:
                _SHARED.popitem(last=False)
    return value


def _bar(total: int, progress: bool, desc: str, unit: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=not (progress and sys.stderr.isatty()))
