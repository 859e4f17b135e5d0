"""The certifier contract (`certroa.testing`): every certifier on every case, and the contract catching bad regions."""

import numpy as np
import pytest

from certroa.certificates import certify_quadratic, lqr_matrix, sep_neighbourhood
from certroa.regions import Ball, QuadraticSublevel, Union
from certroa.testing import assume_verified, boundary_samples, check_certifier, region_samples

# certifiers that run in seconds on every case; the neural certificate runs the same contract on its stored
# certificates (tests/certificates/neural/test_neural_soundness.py), the optimised quadratic on Case I
# (tests/certificates/test_quadratic_baselines.py)
CERTIFIERS = {
    "sep_neighbourhood": sep_neighbourhood,
    "lqr": lambda s: certify_quadratic(s, lqr_matrix(s), method="lqr", rel_tol=1.0, max_cells=100_000),
}


@pytest.mark.parametrize("method", sorted(CERTIFIERS))
def test_every_certifier_passes_the_contract(case, method):
    region = CERTIFIERS[method](case)
    assert region.kind == "verified"
    report = check_certifier(case, region, n=5_000, n_boundary=1_000, seed=1)
    assert report.labels.shape == (6_000,) and report.lie is not None


def test_boundary_samples_are_inside_and_next_to_the_boundary():
    region = QuadraticSublevel(np.diag([1.0, 4.0]), 1.0, kind="reference", status="inconclusive")
    Xb = boundary_samples(region, 500, seed=0)
    v = region.value(Xb)
    assert np.all(v <= 1.0) and np.all(v > 1.0 - 1e-4)
    X = region_samples(region, 500, seed=0)
    assert np.all(region.contains(X)) and np.quantile(region.value(X), 0.5) < 0.7  # uniform: mass inside too


def test_the_contract_refutes_a_region_that_is_too_large(cases):
    system = cases["case1"]
    lqr = certify_quadratic(system, lqr_matrix(system), method="lqr", rel_tol=1.0, max_cells=100_000)
    claimed = assume_verified(QuadraticSublevel(lqr.P, 40 * lqr.c, name="too_large",
                                                evidence={"exclusion": lqr.evidence["exclusion"]}), system,
                              "claimed by the test, 40 times the proven level")
    with pytest.raises(AssertionError, match="unstable|Vdot >= 0"):
        check_certifier(system, claimed, n=2_000, n_boundary=500)


def test_the_contract_refutes_a_false_decrease_claim(cases):
    # x' = A x with A Hurwitz but far from normal is globally stable, so no oracle label can refute the set;
    # V = |x|^2 rises where x^T (A + A^T) x > 0, and the decrease check says so
    from certroa.systems import generic

    system = generic(lambda x: [-x[0] + 10 * x[1], -2 * x[1]], n=2, name="non_normal")
    region = assume_verified(QuadraticSublevel(np.eye(2), 0.5, name="unit_disk"), system, "claimed by the test")
    with pytest.raises(AssertionError, match="decrease claim is false"):
        check_certifier(system, region, n=2_000, n_boundary=200, exclude=Ball(1e-3, 2))


def test_kind_and_status_rules(cases):
    system = cases["case1"]
    E = sep_neighbourhood(system)
    est = Union([E, Ball(0.1, 2)], name="estimate")  # probabilistic / estimated: rules and round trip only
    assert check_certifier(system, est, n=500, n_boundary=100).labels is None
    wrong = Union([E, Ball(0.1, 2)], name="wrong", kind="reference", status="verified")
    with pytest.raises(AssertionError, match="kind 'reference' with status 'verified'"):
        check_certifier(system, wrong, n=500, n_boundary=100)
    mutant = assume_verified(QuadraticSublevel(E.P, E.c, evidence={"verdict": {"strategy": "drop_hessian"}}), system,
                             "claimed by the test")
    with pytest.raises(AssertionError, match="drop_hessian"):
        check_certifier(system, mutant, n=500, n_boundary=100)
    moved = QuadraticSublevel(E.P, 100 * E.c, name="moved")  # labelled verified with the record of another set
    moved.proof, moved.kind, moved.status = E.proof, "verified", "verified"
    with pytest.raises(AssertionError, match="another set"):
        check_certifier(system, moved, n=500, n_boundary=100)
