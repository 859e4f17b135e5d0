"""`SYMBOLIC_LOCK`: one lock for building CasADi expressions in a process.

CasADi releases the GIL inside its calls, and the reference counts of its expression graph (SX nodes, the shared
constant nodes 0 and 1 among them) are not atomic, so two threads that build or free expressions at the same time
can corrupt them: a crash, or worse a wrong graph.  Work does reach threads: the verifier's pieces on a thread
pool, a Dask worker with several threads, the flow certifier's pool.  So every lazy build of a tape or a
derivative (a system's Jacobian and Hessian tapes, a candidate's Lie-derivative tapes) and every (de)serialisation
of a CasADi Function holds this lock:

    with SYMBOLIC_LOCK:
        tape = Tape(x, ca.jacobian(f, x))

Numeric evaluation needs no lock: the tapes replay in numpy, and a CasADi Function keeps per-call memory.  The
lock is re-entrant (a build may build another).  Take a `cached_property`'s value *before* taking the lock, never
inside it: Python 3.11's `cached_property` holds a lock of its own while it computes, and taking the two in both
orders would deadlock.
"""

from __future__ import annotations

import threading

SYMBOLIC_LOCK = threading.RLock()
