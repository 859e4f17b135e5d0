"""Mutation tests: deliberately unsound verifier variants (test-only `VerifierSettings._mutation`) are caught.

(c) zero margin at the SEP (`skip_sep_cells`: cells around the SEP accepted without a verified neighbourhood):
    on `ring_system` the mutated verifier accepts {|x|^2 <= 1}; the soundness battery finds unstable states
    in it; the correct verifier refutes the same level.
(a) Hessian term dropped and (b) l2 Lipschitz constant with the l-inf half-width: on purpose-built cells the
    mutated cell test claims `Vdot < 0` on a cell that contains a point with `Vdot > 0` (dense check);
    the correct cell test does not.  (Region-level versions: see the report in benchmarks/results/quadratic.md.)
"""

import casadi as ca
import numpy as np
import pytest
from purpose_built import ring_system
from soundness import battery

from certroa.certificates import QuadraticCandidate, VerifierSettings, sep_neighbourhood, verify_level
from certroa.certificates.verifier import _test_cells
from certroa.regions import QuadraticSublevel
from certroa.systems import generic

PROVEN = 3


def _dense_max_lie(system, cand, lo, hi, k=81):
    u = np.linspace(0.0, 1.0, k)
    X = np.stack(np.meshgrid(lo[0] + (hi[0] - lo[0]) * u, lo[1] + (hi[1] - lo[1]) * u), -1).reshape(-1, 2)
    return cand.lie(system, X).max()


def _cell_code(system, cand, lo, hi, mutation):
    s = VerifierSettings(use_lie_upper=False, _mutation=mutation)
    return int(_test_cells(system, cand, 1e9, None, lo[None], hi[None], s)[0][0])


def test_zero_sep_margin_accepts_a_level_the_battery_refutes():
    system = ring_system()
    cand, c = QuadraticCandidate(np.eye(2)), 1.0
    E = sep_neighbourhood(system)
    broken = verify_level(system, cand, c, exclude=E, settings=VerifierSettings(_mutation="skip_sep_cells"))
    assert broken.status == "verified"
    region = QuadraticSublevel(np.eye(2), c, name="mutated", kind="probabilistic", status="estimated")
    res = battery(system, region, n=2000, seed=0)
    assert res.n_unstable > 100  # states with r > 0.2 go to the cycle r = 0.4
    correct = verify_level(system, cand, c, exclude=E)
    assert correct.status == "refuted"
    r = np.linalg.norm(correct.counterexamples, axis=1)
    assert np.all((r > 0.2) & (r < 0.4))  # the counterexamples are where Vdot really is >= 0


def test_dropped_hessian_term_proves_a_violated_cell():
    # saturated flow: Df ~ 0 far out, so grad V . f changes only through grad V (the Hessian term)
    system = generic(lambda x: ca.vertcat(-ca.tanh(x[0]), -ca.tanh(x[1])), 2, name="saturated")
    cand = QuadraticCandidate(np.array([[1.0, 2.0], [2.0, 5.0]]))
    lo, hi = np.array([8.8, -3.3]), np.array([9.2, -2.9])
    assert _dense_max_lie(system, cand, lo, hi) > 0.5
    assert _cell_code(system, cand, lo, hi, "drop_hessian") == PROVEN
    assert _cell_code(system, cand, lo, hi, None) != PROVEN


@pytest.mark.parametrize("frac", [0.8, 0.9])
def test_linf_radius_proves_a_violated_cell(frac):
    # saddle at u = (x1 + x2)/sqrt(2) = 1: grad of Vdot points along the cell diagonal, where the l2 radius
    # is sqrt(n) times the l-inf half-width
    def f(x):
        u, v = (x[0] + x[1]) / np.sqrt(2), (x[0] - x[1]) / np.sqrt(2)
        hu, hv = -u + u**3, -v
        return ca.vertcat((hu + hv) / np.sqrt(2), (hu - hv) / np.sqrt(2))

    system = generic(f, 2, name="diagonal_saddle")
    cand = QuadraticCandidate(np.eye(2))
    r = 0.02
    z = np.full(2, (1 - frac * r) / np.sqrt(2))
    lo, hi = z - r / np.sqrt(2), z + r / np.sqrt(2)
    assert _dense_max_lie(system, cand, lo, hi) > 0
    assert _cell_code(system, cand, lo, hi, "linf_radius") == PROVEN
    assert _cell_code(system, cand, lo, hi, None) != PROVEN
