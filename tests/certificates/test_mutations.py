"""Mutation tests: deliberately unsound cell tests (`mutants.py`, passed as `verify_level(cell_test=...)`) are caught.

(c) zero margin at the SEP (`skip_sep_cells`: cells around the SEP accepted without a verified neighbourhood):
    on `ring_system` the mutated verifier accepts {|x|^2 <= 1}; the oracle finds unstable states
    in it; the correct verifier refutes the same level.
(a) Hessian term dropped (`drop_hessian`), region level: on the saturated flow `f = -tanh(x)` with the
    dented candidate `DentCandidate(x0=(4, 4), a=20, w=2)` (purpose_built.py) the mutated verifier *verifies*
    `{V <= 100}` minus the SEP neighbourhood; the decrease check (`certroa.testing.sampled_lie`) finds samples of that
    set with `Vdot >= 0` (all inside the dent); the correct verifier with the same settings refutes the level,
    with a counterexample inside the dent.  The refuted claim is the decrease condition, not "in the ROA": the
    flow is globally stable, so no oracle label can refute it (see benchmarks/results/quadratic.md).
    Also shown at cell level (skewed quadratic P on the saturated flow).
(b) l2 Lipschitz constant with the l-inf half-width (`linf_radius`), region level: on `kink_system` (a
    Lipschitz field whose Vdot, for `V = |x|^2`, is a sharp l1 pyramid peaked at a vertex (p, p) of the
    verifier's initial grid, positive only on a small diamond there) the mutated verifier *verifies* `{V <= 1.5}`
    minus a ball around the SEP: each of the four cells around the peak has `g(z) + L_g h < 0` while the true
    rise to the corner is about `sqrt 2 L_g h`.  The decrease check finds samples with `Vdot >= 0`, the
    oracle finds unstable states (they stop on the curve of equilibria around the diamond), and the
    correct verifier with the same settings refutes the level.  Also shown at cell level (diagonal saddle).
"""

import casadi as ca
import numpy as np
import pytest
from mutants import MUTANTS, DropHessian, LinfRadius, SkipSepCells
from purpose_built import CandidateSublevel, DentCandidate, kink_system, ring_system

from certroa.certificates import (
    QuadraticCandidate,
    SoundCellTest,
    VerifierSettings,
    certificate_region,
    sep_neighbourhood,
    verify_level,
)
from certroa.certificates.verifier import classify_cells
from certroa.errors import ConfigError
from certroa.regions import Ball
from certroa.systems import generic
from certroa.testing import assume_verified, oracle_labels, region_samples, sampled_lie

PROVEN = 3


def _dense_max_lie(system, cand, lo, hi, k=81):
    u = np.linspace(0.0, 1.0, k)
    X = np.stack(np.meshgrid(lo[0] + (hi[0] - lo[0]) * u, lo[1] + (hi[1] - lo[1]) * u), -1).reshape(-1, 2)
    return cand.lie(system, X).max()


def _cell_code(system, cand, lo, hi, mutation):
    cell_test = SoundCellTest() if mutation is None else MUTANTS[mutation]()
    s = VerifierSettings(use_lie_upper=False)
    return int(classify_cells(system, cand, 1e9, None, lo[None], hi[None], s, cell_test)[0][0])


def test_zero_sep_margin_accepts_a_level_the_oracle_refutes():
    system = ring_system()
    cand, c = QuadraticCandidate(np.eye(2)), 1.0
    E = sep_neighbourhood(system)
    broken = verify_level(system, cand, c, exclude=E, cell_test=SkipSepCells())
    assert broken.status == "verified" and broken.strategy == "skip_sep_cells" and not broken.proven
    region = certificate_region(cand.P, broken, method="mutated")  # the mutant's claim, never kind verified
    assert region.kind == "reference" and region.evidence["strategy"] == "skip_sep_cells"
    labels = oracle_labels(system, region_samples(region, 2000, seed=0)).labels
    assert np.sum(labels != 1) > 100  # states with r > 0.2 go to the cycle r = 0.4
    correct = verify_level(system, cand, c, exclude=E)
    assert correct.status == "refuted"
    r = np.linalg.norm(correct.counterexamples, axis=1)
    assert np.all((r > 0.2) & (r < 0.4))  # the counterexamples are where Vdot really is >= 0


def _saturated():
    return generic(lambda x: ca.vertcat(-ca.tanh(x[0]), -ca.tanh(x[1])), 2, name="saturated")


# initial_split 7 is left out on purpose: there one examined centre lands in the dent and even the mutated
# verifier refutes (measured); the leak needs every centre to miss the violating set, as any mutation test must
@pytest.mark.parametrize("initial_split", [2, 4, 8])
def test_dropped_hessian_term_accepts_a_level_the_decrease_check_refutes(initial_split):
    # V = |x|^2 - a phi((x - x0)/w): grad V turns over the dent (|Hess V| up to 2 + 6 a / w^2 = 32) where the
    # flow is saturated (|f| ~ sqrt 2, Df ~ sech^2(4) ~ 1e-3), so only the dropped term sup|Hess V| sup|f| sees
    # that grad V . f changes sign inside a cell
    system = _saturated()
    E = sep_neighbourhood(system)
    x0, w = np.array([4.0, 4.0]), 2.0
    cand, c = DentCandidate(x0, a=20.0, w=w), 100.0
    broken = verify_level(system, cand, c, exclude=E,
                          settings=VerifierSettings(initial_split=initial_split), cell_test=DropHessian())
    assert broken.status == "verified"
    Z, lie = sampled_lie(system, cand, region_samples(CandidateSublevel(cand, c), 4000, seed=0), E)
    assert Z.shape[0] > 3900  # E removes only a few samples
    assert np.sum(lie >= 0) >= 10  # 28 measured (seed 0): about 0.5 % of {V <= c} has Vdot >= 0
    assert np.all(np.linalg.norm(Z[lie >= 0] - x0, axis=1) < w)  # all of them in the dent
    correct = verify_level(system, cand, c, exclude=E, settings=VerifierSettings(initial_split=initial_split))
    assert correct.status == "refuted"
    assert np.all(np.linalg.norm(correct.counterexamples - x0, axis=1) < w)
    assert np.all(cand.lie(system, correct.counterexamples) >= 0)


def test_dropped_hessian_term_proves_a_violated_cell():
    # saturated flow: Df ~ 0 far out, so grad V . f changes only through grad V (the Hessian term)
    system = _saturated()
    cand = QuadraticCandidate(np.array([[1.0, 2.0], [2.0, 5.0]]))
    lo, hi = np.array([8.8, -3.3]), np.array([9.2, -2.9])
    assert _dense_max_lie(system, cand, lo, hi) > 0.5
    assert _cell_code(system, cand, lo, hi, "drop_hessian") == PROVEN
    assert _cell_code(system, cand, lo, hi, None) != PROVEN


def test_linf_radius_accepts_a_level_both_checks_refute():
    cand, c, k = QuadraticCandidate(np.eye(2)), 1.5, 61
    lo0, hi0 = cand.sublevel_box(c)
    edges = np.linspace(lo0[0], hi0[0], k + 1)  # the verifier's initial grid (initial_split = k)
    p = edges[np.argmin(np.abs(edges - 0.72))]  # a grid vertex near the diagonal point at radius 1
    system = kink_system(p)
    E = assume_verified(Ball(0.3, 2, name="sep ball"), system, "f = -x on |x|_1 < 1.2: the ball is invariant")
    s = dict(initial_split=k, use_lie_upper=False)  # the Lipschitz path only: the one the mutation changes
    broken = verify_level(system, cand, c, exclude=E, settings=VerifierSettings(**s), cell_test=LinfRadius())
    assert broken.status == "verified" and not broken.proven
    region = CandidateSublevel(cand, c)
    Z, lie = sampled_lie(system, cand, region_samples(region, 1_000_000, seed=0), E)
    assert np.sum(lie >= 0) >= 10  # 27 measured (seed 0)
    assert np.all(np.abs(Z[lie >= 0] - p).sum(1) < 0.2 * 0.03 / 1.03 * (1 + 1e-6))  # all in the diamond
    X = region_samples(certificate_region(cand.P, broken, method="mutated"), 20_000, seed=0)
    labels = oracle_labels(system, X, safe_region=E).labels
    assert np.sum(labels != 1) >= 3  # 9 measured: states that stop on the equilibria around the diamond
    bad = X[labels != 1]
    r = np.linalg.norm(bad, axis=1)
    assert np.all(np.abs(bad[:, 0] - bad[:, 1]) / np.sqrt(2) < 0.005 * r)  # all in the diamond's radial shadow
    assert np.all(r > np.sqrt(2) * p - 0.01)
    correct = verify_level(system, cand, c, exclude=E, settings=VerifierSettings(**s))
    assert correct.status == "refuted"
    assert np.all(cand.lie(system, correct.counterexamples) >= 0)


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


def test_dent_candidate_bounds_hold_on_sampled_boxes():
    # the region-level (a) test blames the mutation, so the candidate's own bounds must be rigorous:
    # dense samples of random boxes around the dent stay within v_lo..v_hi, grad_sup and hess_sup
    cand = DentCandidate(np.array([4.0, 4.0]), a=20.0, w=2.0)
    rng = np.random.default_rng(3)
    lo = rng.uniform(0.5, 6.5, (40, 2))
    hi = lo + rng.uniform(0.05, 2.0, (40, 2))
    cb = cand.cell_bounds(lo, hi)
    e = 1e-5
    for k in range(40):
        X = lo[k] + (hi[k] - lo[k]) * rng.uniform(0, 1, (400, 2))
        v, g = cand.value(X), cand.grad(X)
        assert np.all(v >= cb.v_lo[k]) and np.all(v <= cb.v_hi[k])
        assert np.all(np.linalg.norm(g, axis=1) <= cb.grad_sup[k])
        Hs = np.stack([(cand.grad(X + e * u) - cand.grad(X - e * u)) / (2 * e) for u in np.eye(2)], 1)
        assert np.all(np.linalg.norm(Hs, ord=2, axis=(1, 2)) <= cb.hess_sup[k] * (1 + 1e-6))
    # the gradient formula itself, against central differences of V
    X = rng.uniform(2.5, 5.5, (50, 2))
    num = np.stack([(cand.value(X + e * u) - cand.value(X - e * u)) / (2 * e) for u in np.eye(2)], 1)
    assert np.allclose(num, cand.grad(X), atol=1e-6)


def test_a_mutant_cannot_pass_for_the_production_cell_test(cases):
    case1 = cases["case1"]

    class Impostor(DropHessian):
        name = "production"

    with pytest.raises(ConfigError, match="^Impostor changes the cell test.*'production'"):  # names the class
        verify_level(case1, QuadraticCandidate(np.eye(2)), 0.01, cell_test=Impostor())
    honest = verify_level(case1, QuadraticCandidate(np.eye(2)), 1e-4, exclude=sep_neighbourhood(case1))
    assert honest.strategy == "production" and honest.proven == honest.verified
