"""`single_threaded()`: torch's (and optionally BLAS's) thread count held at 1 inside a block, restored after.

certroa's torch work is many small batches (the oracle's traced steps, the neural certificate's cell bounds), for
which extra intra-op threads only contend (5x slower measured on the shared 2-core machine), and the oracle's
workers parallelise across chunks.  A library call must not change the caller's process, so the count is set
for the block and the caller's value restored on the way out, exceptions included:

    with single_threaded():              # torch.get_num_threads() == 1 here
        ...
    with single_threaded(blas=True):     # numpy's BLAS as well (threadpoolctl)
        ...

Why by hand for torch: threadpoolctl limits BLAS / OpenMP pools but not torch's intra-op pool
(`torch.set_num_threads`), which has no context manager of its own.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager


@contextmanager
def single_threaded(blas: bool = False):
    """Hold torch at one thread inside the block (only if torch is imported) and, with `blas`, numpy's BLAS."""
    torch = sys.modules.get("torch")
    old = torch.get_num_threads() if torch is not None else None
    limits = None
    if blas:
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:  # optional; only speed depends on it
            threadpool_limits = None
        if threadpool_limits is not None:
            limits = threadpool_limits(limits=1, user_api="blas")
    try:
        if old is not None and old != 1:
            torch.set_num_threads(1)
        yield
    finally:
        if old is not None and torch.get_num_threads() != old:
            torch.set_num_threads(old)
        if limits is not None:
            limits.restore_original_limits()
