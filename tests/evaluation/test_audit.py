"""Audit: the Clopper-Pearson bound, uniform samples of a region, and the statement it makes on a known truth."""

import numpy as np
from scipy.stats import binom

from certroa.cli import main
from certroa.evaluation.audit import audit_region, clopper_pearson_upper, samples_needed, uniform_samples
from certroa.oracle import FunctionOracle, OracleSettings
from certroa.regions import Ball


def test_bound_solves_the_binomial_tail():
    for k, N, beta in ((0, 13_816, 1e-6), (3, 2000, 1e-3), (10, 500, 0.05)):
        eps = clopper_pearson_upper(k, N, beta)
        assert abs(binom.cdf(k, N, eps) - beta) < 1e-9 * max(1.0, beta) + 1e-12
    assert samples_needed(1e-3, 1e-6) == 13_816  # the number: ceil(ln(1e6) / 1e-3)
    assert 9.9e-4 < clopper_pearson_upper(0, 13_816, 1e-6) <= 1e-3
    assert clopper_pearson_upper(5, 5, 0.1) == 1.0


def test_uniform_samples_fill_the_region(rng):
    ball = Ball(0.5, 3, center=[0.2, 0.0, 0.0])
    X, drawn = uniform_samples(ball, 4000, rng)
    assert X.shape == (4000, 3) and ball.contains(X).all() and drawn >= 4000
    assert abs(4000 / drawn - np.pi / 6) < 0.03  # the ball's share of its bounding cube, from the draws used
    np.testing.assert_allclose(X.mean(0), [0.2, 0.0, 0.0], atol=0.03)
    # uniform in a ball of radius R: P(|x - c| <= R/2) = 1/8
    assert abs(np.mean(np.linalg.norm(X - [0.2, 0, 0], axis=1) <= 0.25) - 0.125) < 0.02


def _disk_oracle(radius):
    return FunctionOracle(lambda x: bool(np.linalg.norm(x) < radius), n=2, settings=OracleSettings(t_max=1.0),
                          chunk_size=4096)


def test_audit_bounds_a_known_unstable_fraction():
    region = Ball(1.0, 2)
    p = 1 - 0.95**2  # the oracle's stable set is the disk of radius 0.95: this share of the region is unstable
    res = audit_region(region, _disk_oracle(0.95), samples=3000, confidence=0.999, seed=3)
    assert abs(res.unstable / 3000 - p) < 0.02 and res.eps >= p
    clean = audit_region(Ball(0.9, 2), _disk_oracle(0.95), samples=3000, confidence=0.999, seed=3)
    assert clean.unstable == 0 and abs(clean.eps - (1 - 0.001 ** (1 / 3000))) < 1e-12


def test_audit_command(tmp_path, capsys):
    path = Ball(0.05, 2, name="tiny", kind="reference", status="estimated").save(tmp_path / "tiny.npz")
    code = main(["audit", str(path), "--case", "case1", "--samples", "40", "--confidence", "1-1e-3", "--seed", "5",
                 "--json", str(tmp_path / "audit.json")])
    out = capsys.readouterr().out
    assert code == 0 and "0 unstable of 40" in out and "0.999" in out
    assert (tmp_path / "audit.json").exists()
