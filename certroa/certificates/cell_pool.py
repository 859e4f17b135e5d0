"""The verifier's cells on an executor: each batch of cells cut into pieces, classified by workers, joined in order.

`classify_cells` decides every cell from that cell's box alone (`verifier.py`), so classifying a batch in pieces
and concatenating the codes in piece order gives the codes of the whole batch, whatever the number of workers or
the order they finish in (`certroa.executors.map_ordered` collects in submission order); the verifier then walks
the same queue and returns the same verdict as the serial run.  Only the pieces travel; the job (system,
candidate, exclusion, settings, cell test) is pickled once per verifier call and unpickled once per worker
(`_JOBS`, keyed by the digest of its bytes, so the bisection's calls on one candidate reuse it).
"""

from __future__ import annotations

import hashlib
import pickle

import numpy as np

from certroa.executors import map_ordered
from certroa.threads import single_threaded

#: cells per piece of work sent to a worker (per-task overhead against load balance; benchmarks/scale_out.py)
PIECE_CELLS = 5_000

#: worker-side cache of the last job unpickled: `{digest: (system, candidate, exclude, settings, cell_test)}`
_JOBS: dict[str, tuple] = {}


def cell_job(system, candidate, exclude, settings, cell_test) -> tuple[str, bytes]:
    """`(digest, bytes)` of the job every piece of one verifier call needs."""
    blob = pickle.dumps((system, candidate, exclude, settings, cell_test), protocol=pickle.HIGHEST_PROTOCOL)
    return hashlib.sha256(blob).hexdigest(), blob


def _classify_piece(key: str, blob: bytes, c: float, lo: np.ndarray, hi: np.ndarray):
    # imported here: verifier.py imports this module
    from certroa.certificates.verifier import classify_cells

    job = _JOBS.get(key)
    if job is None:
        job = pickle.loads(blob)
        _JOBS.clear()  # one job per worker at a time: memory stays flat
        _JOBS[key] = job
    system, candidate, exclude, settings, cell_test = job
    with single_threaded():  # torch at one thread per piece, as the oracle's chunks: workers are the parallelism
        return classify_cells(system, candidate, c, exclude, lo, hi, settings, cell_test)


def classify_on(executor, job: tuple[str, bytes], c: float, lo: np.ndarray, hi: np.ndarray,
                piece: int = PIECE_CELLS) -> tuple[np.ndarray, np.ndarray]:
    """`classify_cells` of the `(m, n)` cells `[lo, hi]` on `executor`, in pieces of `piece` cells:
    `(codes (m,), centres (m, n))`, equal to one call on the whole batch."""
    key, blob = job
    items = [(key, blob, float(c), lo[i:i + piece], hi[i:i + piece]) for i in range(0, lo.shape[0], piece)]
    parts = map_ordered(_classify_piece, items, executor, desc="verifier cells", unit="cell",
                        weights=[len(it[3]) for it in items])
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
