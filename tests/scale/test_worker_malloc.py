"""A LocalCluster's worker processes reuse freed arrays instead of mapping them afresh (`executors.WORKER_MALLOC`).

Dask's default worker environment (`MALLOC_TRIM_THRESHOLD_=65536`) switches glibc's dynamic mmap threshold off,
so every array above 128 KiB is mapped and page-faulted again on each allocation: the flow step ran 1.8x slower
in a worker than in the caller.  The test counts minor page faults of a loop that allocates and frees a 16 MB
array in a worker of `open_executor("dask")`: with the heap reused it is a few hundred in all (337 measured, the
caller's own count 328), against 13 236 in a worker of a plain `Client()` (2026-12-17, this machine), where every
array is mapped afresh.
"""

import pytest

from certroa.executors import WORKER_MALLOC, open_executor

pytest.importorskip("dask.distributed")


def _faults_of_reused_arrays(passes: int = 40) -> tuple[int, dict]:
    import os
    import resource

    import numpy as np

    np.ones(2_000_000).sum()  # first use: the heap grows once
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(passes):
        a = np.ones(2_000_000)  # 16 MB, written: every page is touched
        a.sum()
        del a
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
    return faults, {k: os.environ.get(k) for k in WORKER_MALLOC}


@pytest.mark.slow
def test_worker_processes_reuse_freed_arrays():
    import dask

    with open_executor("dask", workers=1) as h:
        faults, env = h.executor.submit(_faults_of_reused_arrays).result()
    assert env == WORKER_MALLOC
    assert faults < 3000, faults  # mapped afresh: ~13 000
    # the setting is for the cluster's workers only, not left in the caller's Dask config
    assert "MALLOC_MMAP_THRESHOLD_" not in dask.config.get("distributed.nanny.pre-spawn-environ")
