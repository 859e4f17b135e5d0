"""verify_level: proofs on known systems, checked counterexamples, exclusion and domain rules."""

import casadi as ca
import numpy as np
import pytest

import certroa
from certroa.certificates import QuadraticCandidate, VerifierSettings, lqr_matrix, sep_neighbourhood, verify_level
from certroa.errors import ConfigError, VerificationError
from certroa.regions import Ball
from certroa.systems import generic


@pytest.fixture(scope="module")
def case1():
    return certroa.load_case("case1")


def test_linear_system_verified_at_large_level():
    s = generic(lambda x: ca.vertcat(-x[0] + 0.5 * x[1], -x[1]), 2, name="linear")
    cand = QuadraticCandidate(lqr_matrix(s))
    v = verify_level(s, cand, 50.0, exclude=sep_neighbourhood(s))
    assert v.status == "verified" and v.n_proven > 0 and v.n_unresolved == 0


def test_counterexample_is_real(case1):
    cand = QuadraticCandidate(lqr_matrix(case1))
    E = sep_neighbourhood(case1)
    v = verify_level(case1, cand, 3.0, exclude=E)
    assert v.status == "refuted" and v.counterexamples.shape[0] > 0
    X = v.counterexamples
    g = np.einsum("mi,mi->m", 2 * X @ cand.P, case1.f(X))  # independent float evaluation
    assert np.all(g >= 0) and np.all(cand.value(X) <= 3.0) and not np.any(E.contains(X))
    assert np.all((v.counterexample_lo <= X) & (X <= v.counterexample_hi))


def test_without_exclusion_never_verified(case1):
    cand = QuadraticCandidate(lqr_matrix(case1))
    v = verify_level(case1, cand, 0.05, settings=VerifierSettings(max_depth=12))
    assert v.status != "verified"  # Vdot(0) = 0: no margin at the SEP
    assert verify_level(case1, cand, 0.05, exclude=sep_neighbourhood(case1)).status == "verified"


def test_exclusion_must_be_verified(case1):
    cand = QuadraticCandidate(lqr_matrix(case1))
    with pytest.raises(VerificationError, match="verified"):
        verify_level(case1, cand, 0.05, exclude=Ball(0.1, 2))  # kind 'reference'


class _NoBox(QuadraticCandidate):
    def sublevel_box(self, c):
        return None


def test_domain_boundary_is_checked(case1):
    cand = _NoBox(lqr_matrix(case1))
    E = sep_neighbourhood(case1)
    with pytest.raises(ConfigError, match="domain"):
        verify_level(case1, cand, 0.05, exclude=E)
    big = verify_level(case1, cand, 0.1, exclude=E, domain=(-np.ones(2), np.ones(2)))
    assert big.status == "verified"
    cut = verify_level(case1, cand, 0.1, exclude=E, domain=(-0.05 * np.ones(2), 0.05 * np.ones(2)))
    assert cut.status == "inconclusive" and "boundary" in cut.reason


def test_settings_are_validated():
    with pytest.raises(ConfigError, match="initial_split"):
        VerifierSettings(initial_split=0)
    with pytest.raises(ConfigError, match="unknown"):
        VerifierSettings().override(time_limit=10.0)  # budgets are cells, never seconds


def test_contraction_changes_the_work_not_the_verdict():
    s = certroa.load_case("case2")
    cand, E = QuadraticCandidate(lqr_matrix(s)), sep_neighbourhood(s)
    on = verify_level(s, cand, 0.5, exclude=E)
    off = verify_level(s, cand, 0.5, exclude=E, settings=VerifierSettings(contract=False))
    assert on.verified and off.verified and on.n_cells < off.n_cells
    assert verify_level(s, cand, 4.0, exclude=E).status == "refuted"


def test_field_error_of_a_linear_change_is_charged():
    from certroa.systems.transform import linear_change

    s = generic(lambda x: ca.vertcat(-x[0] + 0.5 * x[1], -x[1]), 2, name="linear")
    sy = linear_change(s, np.array([[2.0, 0.3], [0.1, 1.0]]))
    assert sy.meta["field_rel_error"] > 0
    cand = QuadraticCandidate(lqr_matrix(sy))
    assert verify_level(sy, cand, 5.0, exclude=sep_neighbourhood(sy)).verified
    sy.meta["field_rel_error"] = 10.0  # a field known only to 1000 %: nothing can be proven
    assert not verify_level(sy, cand, 5.0, exclude=sep_neighbourhood(sy),
                            settings=VerifierSettings(max_cells=20_000)).verified
