"""The ring family of the scaling benchmarks: dimensions, a stable SEP, and the file form equals the object."""

import numpy as np
import pytest

import certroa
from certroa.systems.ring import ring_case, ring_case_text, ring_network


@pytest.mark.parametrize("N", [2, 3, 5, 6])
def test_ring_has_n_2n_minus_2_and_a_hurwitz_sep(N):
    s = ring_network(N)
    assert s.n == 2 * (N - 1) and s.name == f"ring{N}"
    assert len(s.meta["lines"]) == (1 if N == 2 else N)
    assert np.max(s.eigenvalues.real) < 0
    G = np.array(s.meta["Y"]["G"])
    assert np.max(np.abs(G - np.diag(np.diag(G)))) > 0  # lossy lines: transfer conductances present
    assert abs(sum(u["P"] for u in ring_case(N)["system"]["unit"])) <= 0.5


def test_ring_case_text_loads_to_the_same_system(tmp_path, rng):
    p = tmp_path / "ring4.toml"
    p.write_text(ring_case_text(4, P=0.3))
    X = rng.uniform(-0.8, 0.8, (10, 6))
    assert np.array_equal(certroa.load_case(p).f(X), ring_network(4, P=0.3).f(X))


def test_ring_needs_two_units():
    with pytest.raises(ValueError, match="N >= 2"):
        ring_case(1)
