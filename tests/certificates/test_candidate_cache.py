"""A candidate's per-system tape cache keeps its systems alive.

The caches are keyed by `id(system)`.  If a system could be freed while its tapes stay cached, a new system could
be given the same id and be handed the old field's tapes: bounds of the wrong f, an unsound proof.  So an entry
keeps its system alive, and a candidate used on two systems bounds each with its own field.
"""

import gc
import weakref

import casadi as ca
import numpy as np

from certroa.certificates import QuadraticCandidate
from certroa.systems import generic


def _linear(a):
    return generic(lambda x: ca.vertcat(a * x[0], a * x[1]), 2, name=f"lin{a}")


def test_a_cached_system_stays_alive_while_its_tapes_are_cached():
    cand = QuadraticCandidate(np.eye(2))
    system = _linear(-1.0)
    lo, hi = np.array([[0.1, 0.1]]), np.array([[0.2, 0.2]])
    cand.lie_upper(system, lo, hi)
    ref = weakref.ref(system)
    del system
    gc.collect()
    assert ref() is not None  # kept by the cache: its id cannot be reused by another system


def test_every_cached_system_stays_alive():
    """Two systems through one candidate: each entry keeps its own system (not only the last one cached)."""
    cand = QuadraticCandidate(np.eye(2))
    lo, hi = np.array([[0.1, 0.1]]), np.array([[0.2, 0.2]])
    systems = [_linear(-1.0), _linear(-2.0)]
    for s in systems:
        cand.lie_upper(s, lo, hi)
    refs = [weakref.ref(s) for s in systems]
    del systems, s
    gc.collect()
    assert all(r() is not None for r in refs)


def test_one_candidate_bounds_each_system_with_its_own_field():
    """`f = -a x`, `V = |x|^2`: `Vdot = -2 a |x|^2`, whose sup over [0.1, 0.2]^2 is exactly `-0.04 a`.  A bound made
    with the other system's tape would be below that sup for a = 1 (unsound), or at least -0.04 for a = 5 (where this
    field's bound is below -0.1)."""
    cand = QuadraticCandidate(np.eye(2))
    lo, hi = np.array([[0.1, 0.1]]), np.array([[0.2, 0.2]])
    for _ in range(5):  # fresh systems, the previous ones dropped each time
        for a in (1.0, 5.0):
            bound = cand.lie_upper(_linear(-a), lo, hi)[0]
            assert -0.04 * a <= bound and (a == 1.0 or bound < -0.1), (a, bound)


def test_a_pickled_candidate_rebuilds_its_tapes_and_bounds_alike():
    """`__getstate__` drops the SX tapes (unpicklable) and their systems; the copy rebuilds them on first use and
    gives the same bounds."""
    import pickle

    cand = QuadraticCandidate(np.array([[2.0, 0.3], [0.3, 1.0]]))
    system = _linear(-1.5)
    lo, hi = np.array([[0.1, -0.2], [-0.4, 0.3]]), np.array([[0.2, 0.1], [-0.1, 0.5]])
    ref = cand.lie_upper(system, lo, hi)
    state = cand.__getstate__()
    assert state["_tapes"] == {} and state["_systems"] == {}
    assert cand._tapes  # the original keeps its cache
    copy = pickle.loads(pickle.dumps(cand))
    assert copy._tapes == {} and copy._systems == {}
    np.testing.assert_array_equal(copy.lie_upper(system, lo, hi), ref)
    np.testing.assert_array_equal(copy.P, cand.P)
