"""Level sets: the sphere minimum bound against the exact eigenvalue answer; bisection returns proven levels."""

import numpy as np
import pytest

import certroa
from certroa.certificates import (
    QuadraticCandidate,
    largest_level,
    level_on_sphere_lower_bound,
    lqr_matrix,
    sep_neighbourhood,
    verify_level,
)
from certroa.errors import ConfigError


def test_sphere_lower_bound_brackets_exact_minimum():
    P = np.array([[3.0, 1.0, 0.0], [1.0, 2.0, 0.5], [0.0, 0.5, 1.0]])
    cand = QuadraticCandidate(P)
    R = 0.7
    exact = np.linalg.eigvalsh(P)[0] * R * R  # min of x^T P x on ||x|| = R
    lb, ub = level_on_sphere_lower_bound(cand, R)
    assert lb <= exact <= ub * (1 + 1e-12)
    assert exact - lb < 0.05 * exact  # and it is tight, not just safe
    with pytest.raises(ConfigError):
        level_on_sphere_lower_bound(cand, 0.0)


def test_largest_level_is_proven_and_near_the_sampled_limit():
    s = certroa.load_case("case1")
    cand = QuadraticCandidate(lqr_matrix(s))
    E = sep_neighbourhood(s)
    res = largest_level(s, cand, c_init=0.01, exclude=E, rel_tol=0.02)
    assert res.verdict is not None and res.verdict.verified and res.verdict.c == res.c
    # independent sampled check: no sample of {V <= c} has Vdot >= 0 outside E ...
    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, (200_000, 2))
    X = X[(cand.value(X) <= res.c) & ~E.contains(X)]
    assert X.shape[0] > 1000 and np.all(cand.lie(s, X) < 0)
    # ... and a level 10% higher has a sampled failure, so the bisection is not just conservative
    Y = rng.uniform(-1, 1, (400_000, 2))
    Y = Y[(cand.value(Y) <= 1.1 * res.c) & ~E.contains(Y)]
    assert np.any(cand.lie(s, Y) >= 0)
    assert verify_level(s, cand, 1.1 * res.c, exclude=E).status != "verified"


def test_sampled_bracket_bounds_the_search_and_keeps_proofs():
    s = certroa.load_case("case1")
    cand = QuadraticCandidate(lqr_matrix(s))
    E = sep_neighbourhood(s)
    free = largest_level(s, cand, c_init=0.01, exclude=E, rel_tol=0.02)
    # a bracket below the free answer caps the search: every level tried stays below it, all are proven
    cap = 0.5 * free.c
    capped = largest_level(s, cand, c_init=10 * free.c, exclude=E, rel_tol=0.02, c_upper=cap)
    assert max(c for c, _, _ in capped.history) < cap
    assert capped.verdict.verified and 0.9 * cap < capped.c < cap
    # certify_quadratic's sampled bracket reaches the same level with fewer verifier calls than doubling
    from certroa.certificates import certify_quadratic

    bracketed = certify_quadratic(s, cand.P, rel_tol=0.02)
    doubling = certify_quadratic(s, cand.P, rel_tol=0.02, c_upper=None)
    assert bracketed.evidence["search"]["c_upper"] > bracketed.c
    assert len(bracketed.evidence["history"]) < len(doubling.evidence["history"])
    assert bracketed.c > 0.95 * doubling.c
    with pytest.raises(ConfigError):
        largest_level(s, cand, c_init=0.01, exclude=E, c_upper=-1.0)
