"""LQR and optimised quadratic certificates (the LQR one passes the certifier contract on every case in
tests/test_testing.py): the optimised one is larger and passes it too; errors say the fix."""

import numpy as np
import pytest

import certroa
from certroa.certificates import certify_quadratic, lqr_matrix, optimise_quadratic
from certroa.errors import ConfigError, VerificationError
from certroa.testing import check_certifier


def _slice_area(region, system):
    return np.mean([np.pi * region.c / np.sqrt(np.linalg.det(region.P[np.ix_(p, p)]))
                    for p in system.evaluation.slices])


def test_optimised_beats_lqr_on_case1():
    s = certroa.load_case("case1")
    lqr = certify_quadratic(s, lqr_matrix(s), method="lqr", rel_tol=0.03)
    P, hist = optimise_quadratic(s, lqr.P / lqr.c, rounds=4, seed=0)
    opt = certify_quadratic(s, P, method="optimised", rel_tol=0.03, c_init=0.25)
    assert any(h.get("accepted") for h in hist)
    assert _slice_area(opt, s) > 1.2 * _slice_area(lqr, s)
    check_certifier(s, opt, n=10_000, seed=2)


def test_errors_say_the_fix():
    s = certroa.load_case("case1")
    with pytest.raises(ConfigError, match="variant"):
        lqr_matrix(s, variant="care")
    with pytest.raises(VerificationError, match="c_init"):  # a budget too small to prove anything
        certify_quadratic(s, lqr_matrix(s), rel_tol=1.0, max_cells=1)


def test_lqr_variant_is_the_riccati_p_and_the_lyap_default_is_the_linearisations():
    """"LQR" in the tables is control.lyap with Q = I; variant "lqr" is control.lqr's Riccati P with a stated B."""
    import control

    s = certroa.load_case("case1")
    P = lqr_matrix(s)
    assert np.allclose(s.A.T @ P + P @ s.A, -np.eye(2), atol=1e-10)
    B = np.array([[0.0], [1.0]])
    Pr = lqr_matrix(s, "lqr", B=B, Q=np.eye(2), R=np.eye(1))
    assert np.allclose(Pr, control.care(s.A, B, np.eye(2))[0])
    assert np.allclose(s.A.T @ Pr + Pr @ s.A - Pr @ B @ B.T @ Pr, -np.eye(2), atol=1e-9)  # Riccati, not Lyapunov
    with pytest.raises(ConfigError, match="input matrix B"):
        lqr_matrix(s, "lqr")
    with pytest.raises(ConfigError, match="belong to variant 'lqr'"):
        lqr_matrix(s, B=B)


def test_the_riccati_p_is_proven_or_refuted_like_any_candidate():
    """The documented outcome: along the open-loop system V = x^T P_riccati x increases in some directions at
    the SEP (A^T P + P A indefinite), so the verifier proves nothing beyond the exclusion set around the SEP,
    while the Lyapunov P of the same linearisation proves a level far outside it."""
    from certroa.certificates import sep_neighbourhood
    from certroa.certificates.quadratic.certify import level_inside

    s = certroa.load_case("case1")
    Pr = lqr_matrix(s, "lqr", B=np.array([[0.0], [1.0]]))
    assert np.linalg.eigvalsh(s.A.T @ Pr + Pr @ s.A)[-1] > 0
    E = sep_neighbourhood(s)
    region = certify_quadratic(s, Pr, method="lqr (riccati)", max_cells=100_000)
    # verified, but only a set the exclusion already covers
    assert region.kind == "verified" and region.c <= level_inside(Pr, E) * (1 + 1e-9)
    X = np.random.default_rng(0).uniform(-0.2, 0.2, (20_000, 2))
    assert not np.any(region.contains(X) & ~E.contains(X))
    lyap = certify_quadratic(s, lqr_matrix(s), method="lqr", rel_tol=0.3, max_cells=100_000)
    assert lyap.c > 10 * level_inside(lyap.P, E)
