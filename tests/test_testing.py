"""The certifier contract (`certroa.testing`): every certifier on every case, and the contract catching bad regions."""

import numpy as np
import pytest

from certroa.certificates import certify_quadratic, lqr_matrix, sep_neighbourhood
from certroa.regions import Ball, QuadraticSublevel, Union
from certroa.regions.proof import ProofRecord, subject_digest
from certroa.testing import assume_verified, boundary_samples, check_certifier, oracle_labels, region_samples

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


def test_a_record_made_for_another_system_is_refused(cases):
    """Rule 1 binds the record to the system under test: Case I's SEP neighbourhood is no proof for another 2-D
    system, whatever its labels say."""
    E = sep_neighbourhood(cases["case1"])
    with pytest.raises(AssertionError, match="another system"):
        check_certifier(_cubic(), E, n=200, n_boundary=50)


# -- sensitivity: the decrease check at the proven level and the sampled decrease limit (issue #20) -------------------
def _tight_lqr(system):
    """The LQR certificate at the production tolerance (rel_tol 0.02): its level is within 2 % of the verifier's."""
    return certify_quadratic(system, lqr_matrix(system), method="lqr", rel_tol=0.02)


def _inflated(region, factor):
    """What a verifier change that proves `factor` times the level would return: the same evidence, and the same
    verifier record with the level scaled (a record that `certroa.regions.trust.check` accepts for the new set)."""
    out = QuadraticSublevel(region.P, factor * region.c, name=f"lqr_x{factor}", evidence=dict(region.evidence))
    rec = region.proof.to_dict()
    rec["claim"]["level"], rec["subject"] = factor * region.c, subject_digest(out)
    out.proof, out.kind, out.status = ProofRecord.from_dict(rec), "verified", "verified"
    return out


@pytest.mark.parametrize("name", ["case1", pytest.param("case2", marks=pytest.mark.slow)])
def test_a_level_above_the_sampled_decrease_limit_is_refuted(cases, name):
    """Kills the mutant "the verifier proves the level times 1.1" (a lenient margin anywhere in the verifier):
    the oracle battery alone needs x32-x64 (Case I) / x8 (Case II) to see an inflated LQR set, the decrease check
    refutes x1.1.  The report's margin shows why: the proven level sits within 10 % of the sampled decrease limit."""
    system = cases[name]
    lqr = _tight_lqr(system)
    report = check_certifier(system, lqr, n=4_000, n_boundary=1_000, seed=3)
    assert 0 < report.margin and report.decrease_limit < 1.1 * report.level  # measured 1.04 (I), 1.05 (II)
    inflated = _inflated(lqr, 1.1)
    labels = oracle_labels(system, region_samples(inflated, 2_000, seed=3)).labels
    assert np.all(labels == 1)  # no oracle label can refute it: the set still lies in the ROA
    with pytest.raises(AssertionError, match="decrease claim is false"):
        check_certifier(system, inflated, n=4_000, n_boundary=1_000, seed=3)


def test_the_margin_report_follows_the_level(cases):
    system = cases["case1"]
    lqr = certify_quadratic(system, lqr_matrix(system), method="lqr", rel_tol=1.0, max_cells=100_000)
    full = check_certifier(system, lqr, n=2_000, n_boundary=500, seed=0)
    half = check_certifier(system, _inflated(lqr, 0.5), n=2_000, n_boundary=500, seed=0, grow=4.0)  # up to 2 c
    assert full.level == lqr.c and half.level == 0.5 * lqr.c
    assert np.isfinite(full.decrease_limit) and full.margin > 0 and half.margin > full.margin  # same limit, lower c
    assert full.decrease_limit == pytest.approx(half.decrease_limit, rel=0.1)


def test_a_region_without_a_lyapunov_function_gets_the_oracle_battery(cases):
    """The contract for region types without V (a flow certificate, a ball, a union): rules 1-3 only."""
    system = cases["case1"]
    E = sep_neighbourhood(system)
    small = assume_verified(Ball(0.5 * float(np.sqrt(E.c / np.linalg.eigvalsh(E.P)[-1])), 2), system,
                            "half the inner radius of the SEP neighbourhood")
    report = check_certifier(system, small, n=500, n_boundary=200)
    assert report.labels.shape == (700,) and report.lie is None and report.level is None
    too_big = assume_verified(Ball(2.5, 2, name="too_big"), system, "a wrong claim")  # reaches unstable states
    with pytest.raises(AssertionError, match="unstable"):
        check_certifier(system, too_big, n=500, n_boundary=200)
    union = Union.of_verified([E, small], system, name="union")
    assert check_certifier(system, union, n=300, n_boundary=100).n_unstable == 0


def test_the_sep_neighbourhood_is_labelled_without_itself(cases):
    """Its oracle labels run to T_max (the region under test never decides its own labels), and its own V is
    checked: Vdot < 0 on samples of E itself (no exclusion applies to E)."""
    system = cases["case2"]
    E = sep_neighbourhood(system)
    report = check_certifier(system, E, n=1_000, n_boundary=500)
    assert set(report.reasons) == {"converged"}
    assert report.lie is not None and report.lie.shape == (1_500,) and report.margin > 0


def _cubic():
    """`x1' = -x1 + x1^3, x2' = -x2`: with V = |x|^2, Vdot = 2 x1^2 (x1^2 - 1) - 2 x2^2 < 0 iff |x1| < 1 (x != 0),
    so the decrease limit of V is exactly 1."""
    import casadi as ca

    from certroa.systems import generic

    return generic(lambda x: ca.vertcat(-x[0] + x[0] ** 3, -x[1]), 2, name="cubic")


@pytest.mark.parametrize("coords", [None, "rotated"])
def test_expression_sublevel_gets_the_decrease_check(coords):
    """`ExpressionSublevel`'s V joins the decrease check, also when the set is stored in `x = M y`."""
    import casadi as ca

    from certroa.certificates.expression import ExpressionSublevel
    from certroa.testing import lyapunov_function

    system = _cubic()
    E = sep_neighbourhood(system)
    ev = {"exclusion": {"type": E.type_name, **E.evidence}}  # what certroa.verify records (no P, c)
    y = ca.SX.sym("y", 2)
    M = np.eye(2) if coords is None else np.array([[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]]) * 1.5
    x_of_y = ca.mtimes(ca.DM(M), y)
    V = ca.dot(x_of_y, x_of_y)  # |M y|^2 = |x|^2
    box = 1.5 / 1.5 * np.ones(2) if coords else 1.5 * np.ones(2)
    region = assume_verified(ExpressionSublevel(V, y, 0.9, -box, box, coords=None if coords is None else M,
                                                evidence=ev), system, "|x1| < 1 on {|x|^2 <= 0.9}")
    X = np.random.default_rng(0).uniform(-1, 1, (50, 2))
    cand = lyapunov_function(region, system)
    np.testing.assert_allclose(cand.value(X), np.sum(X * X, 1), rtol=1e-12)
    report = check_certifier(system, region, n=2_000, n_boundary=500)
    assert report.decrease_limit == pytest.approx(1.0, abs=0.02) and report.margin > 0
    wrong = assume_verified(ExpressionSublevel(V, y, 1.1, -box, box, coords=None if coords is None else M,
                                               evidence=ev), system, "a wrong claim")
    with pytest.raises(AssertionError, match="unstable|decrease claim is false"):  # here the ROA is |x1| < 1 too
        check_certifier(system, wrong, n=2_000, n_boundary=500)
