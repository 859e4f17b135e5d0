"""LQR and optimised quadratic certificates: verified Regions that pass the soundness battery on every case."""

import numpy as np
import pytest
from soundness import assert_sound

import certroa
from certroa.certificates import certify_quadratic, lqr_matrix, optimise_quadratic
from certroa.errors import ConfigError, VerificationError


@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_lqr_certificate_is_sound(case, tmp_path):
    s = certroa.load_case(case)
    # a budget of cells, not seconds: the same proof on any machine
    region = certify_quadratic(s, lqr_matrix(s), method="lqr", rel_tol=1.0, max_cells=100_000)
    assert region.kind == "verified" and region.evidence["verdict"]["status"] == "verified"
    assert region.c == region.evidence["level"] > 0
    back = certroa.load_region(region.save(tmp_path / "lqr"))
    assert back.status == "verified" and np.allclose(back.P, region.P) and back.c == region.c
    assert back.evidence["verdict"]["n_proven"] == region.evidence["verdict"]["n_proven"]
    assert_sound(s, back, n=10_000, seed=1)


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
    assert_sound(s, opt, n=10_000, seed=2)


def test_errors_say_the_fix():
    s = certroa.load_case("case1")
    with pytest.raises(ConfigError, match="variant"):
        lqr_matrix(s, variant="care")
    with pytest.raises(VerificationError, match="c_init"):  # a budget too small to prove anything
        certify_quadratic(s, lqr_matrix(s), rel_tol=1.0, max_cells=1)
