"""Cells of work on an executor: the verifier's cells and the flow certifier's boxes, cut into pieces, run by
workers, joined in order.

`classify_cells` decides every cell from that cell's box alone (`verifier.py`), and `integrate` integrates every
box with its own step control (`flow/integrate.py`), so running a batch in pieces and concatenating the results in
piece order gives the results of the whole batch, whatever the number of workers or the order they finish in
(`certroa.executors.map_ordered` collects in submission order): the verifier walks the same queue and returns the
same verdict, the flow certifier proves the same boxes, as the serial run.

Only the pieces travel with each task.  What every piece needs (the verifier's job: system, candidate, exclusion,
settings, cell test; the flow's validated step, 28 MB pickled at n = 18, and a round's targets) is pickled once,
broadcast once to a Dask cluster's workers and unpickled once per worker process (`certroa.executors.sharing`),
so the per-task overhead is the round trip and the piece's own arrays (`benchmarks/scale_out.py --parts overhead`).
"""

from __future__ import annotations

import hashlib
import pickle
import weakref

import numpy as np

from certroa.executors import executor_workers, map_ordered, pieces, shared_value, sharing
from certroa.threads import single_threaded

#: cells per piece of work sent to a worker (per-task overhead against load balance; benchmarks/scale_out.py)
PIECE_CELLS = 5_000

#: fewest flow boxes in a piece when a round is spread over the workers.  Not the Dask overhead (36-44 ms a task
#: with the step shared, under 1 % of one box's integration at n = 18) but the integrator's own cost per call: it is
#: vectorised over the boxes of a call, about `4.5 s + 0.23 s * boxes` CPU at ieee39 (benchmarks/results/
#: scale_out.md), so a piece of 64 boxes spends ~75 % of its time on the boxes themselves
MIN_FLOW_PIECE = 64


def cell_job(system, candidate, exclude, settings, cell_test) -> tuple[str, bytes]:
    """`(digest, bytes)` of the job every piece of one verifier call needs."""
    blob = pickle.dumps((system, candidate, exclude, settings, cell_test), protocol=pickle.HIGHEST_PROTOCOL)
    return hashlib.sha256(blob).hexdigest(), blob


def _classify_piece(key: str, payload, c: float, lo: np.ndarray, hi: np.ndarray):
    # imported here: verifier.py imports this module
    from certroa.certificates.verifier import classify_cells

    system, candidate, exclude, settings, cell_test = shared_value(key, payload)
    with single_threaded():  # torch at one thread per piece, as the oracle's chunks: workers are the parallelism
        return classify_cells(system, candidate, c, exclude, lo, hi, settings, cell_test)


def classify_on(executor, job: tuple[str, bytes], c: float, lo: np.ndarray, hi: np.ndarray,
                piece: int = PIECE_CELLS) -> tuple[np.ndarray, np.ndarray]:
    """`classify_cells` of the `(m, n)` cells `[lo, hi]` on `executor`, in pieces of at most `piece` cells:
    `(codes (m,), centres (m, n))`, equal to one call on the whole batch.

    The pieces are as few as `piece` allows and as even as possible (`executors.pieces`: sizes differ by at most
    one, and at least one piece per worker): a call of `classify_cells` has a fixed cost besides its cost per
    cell (at n = 18 the interval Hessian tape, ~90k instructions, is interpreted once per call: ~6 CPU s for 2
    cells or 40), so 400 cells in four pieces of 100 cost four times one call of 400."""
    with sharing(executor) as share:
        ref = share.pickled(*job)
        cuts = pieces(lo.shape[0], executor_workers(executor), piece)
        items = [(*ref, float(c), lo[a:b], hi[a:b]) for a, b in cuts]
        parts = map_ordered(_classify_piece, items, executor, desc="verifier cells", unit="cell",
                            weights=[len(it[3]) for it in items])
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


#: the step's `(digest, bytes)` per step object, so that a certify call pickles its step once, not once a round
_STEP_BLOBS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _pickled(step) -> tuple[str, bytes]:
    try:
        return _STEP_BLOBS[step]
    except (KeyError, TypeError):
        pass
    blob = pickle.dumps(step, protocol=pickle.HIGHEST_PROTOCOL)
    out = (hashlib.sha256(blob).hexdigest(), blob)
    try:
        _STEP_BLOBS[step] = out
    except TypeError:  # not weakly referenceable: pickled again next round
        pass
    return out


def _integrate_piece(step_key: str, step, target_key: str, targets, lo: np.ndarray, hi: np.ndarray, settings):
    from certroa.certificates.flow.integrate import integrate  # imported here: the flow package imports this one

    return integrate(shared_value(step_key, step), shared_value(target_key, targets), lo, hi, settings)


def integrate_on(executor, step, targets, lo: np.ndarray, hi: np.ndarray, settings, bar=None,
                 min_piece: int = MIN_FLOW_PIECE) -> list:
    """`integrate(step, targets, lo[a:b], hi[a:b], settings)` for pieces `(a, b)` of the `(m, n)` boxes on
    `executor`, in order: at most `settings.chunk` boxes a piece, one piece per worker at least while pieces keep
    `min_piece` boxes (`certroa.executors.pieces`).  Returns the `FlowOutcome` of each piece."""
    cuts = pieces(lo.shape[0], executor_workers(executor), settings.chunk, min_piece)
    with sharing(executor) as share:
        sref = share(step) if share.direct else share.pickled(*_pickled(step))
        tref = share(targets)
        items = [(*sref, *tref, lo[a:b], hi[a:b], settings) for a, b in cuts]
        return map_ordered(_integrate_piece, items, executor, desc="flow", unit="box",
                           weights=[b - a for a, b in cuts], bar=bar)
