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
