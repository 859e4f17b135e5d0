"""UGFS archive seeds: the `slice_probes` fraction lies on the evaluation slice planes, the rest fills the box."""

import numpy as np
import pytest

import certroa
from certroa.active import ExpansionSettings
from certroa.active.loop import _probe_seeds
from certroa.errors import ConfigError


def _on_a_slice(X, pairs):
    """Row i lies on some slice plane: every coordinate outside one of the pairs is exactly 0."""
    n = X.shape[1]
    hit = np.zeros(len(X), bool)
    for a, b in pairs:
        others = [k for k in range(n) if k not in (a, b)]
        hit |= np.all(X[:, others] == 0.0, axis=1)
    return hit


def test_slice_fraction_and_box_fill():
    system = certroa.load_case("case2")
    pairs = list(system.evaluation.slices)
    st = ExpansionSettings.from_system(system, slice_probes=0.25, n_init_probes=800)
    X = _probe_seeds(system, st, 0.8, np.random.default_rng(0))
    on = _on_a_slice(X, pairs)
    assert X.shape == (800, 4) and on.sum() == 200  # a uniform 4-D sample is never on a plane
    assert np.all(np.abs(X) <= 0.8)
    # every slice gets seeds, and the planar seeds spread over the window of their plane
    counts = [np.sum(np.all(X[on][:, [k for k in range(4) if k not in p]] == 0, axis=1)) for p in pairs]
    assert min(counts) > 10
    # the paper's search (0) draws the whole box; the same seed gives the same seeds
    st0 = ExpansionSettings.from_system(system, slice_probes=0.0, n_init_probes=800)
    assert _on_a_slice(_probe_seeds(system, st0, 0.8, np.random.default_rng(0)), pairs).sum() == 0
    assert np.array_equal(X, _probe_seeds(system, st, 0.8, np.random.default_rng(0)))
    with pytest.raises(ConfigError, match="slice_probes"):
        ExpansionSettings.from_system(system, slice_probes=1.5)
