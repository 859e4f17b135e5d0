"""`certroa.verify`: a known-valid V is proven at the quadratic certificate's level; a planted violation is refuted
with a rigorously re-checked counterexample; regions save and reload; the CLI maps statuses to exit codes."""


import casadi as ca
import numpy as np
import pytest

import certroa
from certroa.certificates import certify_quadratic, lqr_matrix
from certroa.certificates.expression import ExpressionSettings, ExpressionSublevel
from certroa.errors import ConfigError
from certroa.oracle import SimulationOracle

REL_TOL = 0.03  # both searches' bisection tolerance (certify_quadratic's default and ExpressionSettings')


@pytest.fixture(scope="module")
def smib():
    return certroa.load_case("case1")


def _quadratic(system, P):
    x = system.x_sym
    return ca.mtimes([x.T, ca.DM(P), x])


def _planted(system, P, c):
    """`x^T P x - a exp(-|x - p|^2 / w^2)`: a dent at p (inside {x^T P x <= c / 2}) where grad V turns and Vdot > 0."""
    d = np.array([1.0, 0.0]) * np.sqrt(0.5 * c / P[0, 0])
    x = system.x_sym
    return _quadratic(system, P) - 0.02 * ca.exp(-ca.sumsqr(x - ca.DM(d)) / 0.05**2)


def test_lqr_quadratic_as_an_expression_is_verified_at_the_quadratic_level(smib):
    P = lqr_matrix(smib)
    q = certify_quadratic(smib, P, rel_tol=REL_TOL)
    res = certroa.verify(smib, _quadratic(smib, P), settings=ExpressionSettings(rel_tol=REL_TOL))
    assert res.status == "verified" and res.region.kind == "verified"
    # two bisections with tolerance REL_TOL bracket the same largest provable level (up to verifier differences)
    assert 1 / (1 + REL_TOL) ** 2 <= res.level / q.c <= (1 + REL_TOL) ** 2
    # the region is the same ellipse: it agrees with the quadratic certificate's set at states away from the boundary
    X = np.random.default_rng(0).uniform(-0.3, 0.3, (20000, 2))
    v = np.einsum("mi,ij,mj->m", X, P, X)
    away = np.abs(v - q.c) > 0.1 * q.c
    assert np.array_equal(res.region.contains(X)[away], q.contains(X)[away])


def test_explicit_level_verified_and_a_level_beyond_refuted(smib):
    P = lqr_matrix(smib)
    ok = certroa.verify(smib, _quadratic(smib, P), level=0.2)
    assert ok.status == "verified" and ok.exit_code == 0 and ok.counterexample is None
    bad = certroa.verify(smib, _quadratic(smib, P), level=1.0)  # beyond the sampled decrease limit
    assert bad.status == "refuted" and bad.exit_code == 1 and bad.region.kind == "reference"


def test_planted_violation_is_refuted_with_a_decrease_counterexample(smib):
    P, c = lqr_matrix(smib), 0.2
    V = _planted(smib, P, c)
    res = certroa.verify(smib, V, level=c)
    assert res.status == "refuted"
    x = res.counterexample
    from certroa.certificates.expression import ExpressionCandidate

    cand = ExpressionCandidate(smib, V)
    assert cand.value(x[None])[0] <= c and cand.lie(smib, x[None])[0] >= 0  # what the refutation claims
    # it refutes the decrease of V, not stability: the dynamics are untouched, the state is in the ROA
    assert SimulationOracle(smib).label(x[None]).labels[0] == 1
    # the largest-level search proves a small level and reports a counterexample above it
    search = certroa.verify(smib, V)
    assert search.status == "verified" and search.level < c
    assert search.counterexample is not None and search.counterexample_level > search.level


def test_region_saves_and_reloads(smib, tmp_path):
    P = lqr_matrix(smib)
    res = certroa.verify(smib, lambda x: ca.mtimes([x.T, ca.DM(P), x]), level=0.2)
    path = res.region.save(tmp_path / "v.npz")
    back = certroa.load_region(path)
    assert isinstance(back, ExpressionSublevel) and back.kind == "verified" and back.c == 0.2
    X = np.random.default_rng(1).uniform(-0.3, 0.3, (5000, 2))
    assert np.array_equal(back.contains(X), res.region.contains(X))
    assert back.contains(X).any() and not back.contains(X).all()


def test_face_check_bounds_the_domain(smib):
    P = lqr_matrix(smib)
    res = certroa.verify(smib, _quadratic(smib, P), level=0.2, domain=0.1)  # {V <= 0.2} pokes out of [-0.1, 0.1]^2
    assert res.status == "inconclusive" and res.verdict.domain_boundary
    with pytest.raises(ConfigError, match="domain"):
        certroa.verify(smib, _quadratic(smib, P), level=0.2, domain=([0, 0], [0, 1]))


def test_formula_string_goes_through_the_parser(smib):
    P = lqr_matrix(smib)
    text = f"{float(P[0, 0])!r}*x1**2 + {float(2 * P[0, 1])!r}*x1*x2 + {float(P[1, 1])!r}*x2**2"
    a = certroa.verify(smib, text, level=0.2)
    b = certroa.verify(smib, _quadratic(smib, P), level=0.2)
    assert a.status == b.status == "verified" and a.region.formula == text


# -- CLI ------------------------------------------------------------------------------------------------------
def test_cli_exit_codes(smib, monkeypatch, capsys):
    from certroa.cli import main

    P = lqr_matrix(smib)
    quad = f"{float(P[0, 0])!r}*x1**2 + {float(2 * P[0, 1])!r}*x1*x2 + {float(P[1, 1])!r}*x2**2"
    assert main(["verify", "case1", "--V", quad, "--level", "0.2"]) == 0
    assert main(["verify", "case1", "--V", quad, "--level", "1.0"]) == 1
    assert "counterexample" in capsys.readouterr().out
    assert main(["verify", "case1", "--V", quad, "--level", "0.2", "--max-cells", "4"]) == 3
    assert main(["verify", "case1", "--V", quad, "--domain", "1,2,3"]) == 2
    assert main(["verify", "case1", "--V", "x1 + y", "--level", "0.2"]) == 2


def test_region_in_linear_coordinates(tmp_path):
    """`coords` M: the set `{x = M y : y in D, V(y) <= c}`; contains, bounding box and file round trip."""
    y = ca.vertcat(ca.SX.sym("y1"), ca.SX.sym("y2"))
    M = np.array([[1.0, 0.5], [-0.3, 2.0]])
    region = ExpressionSublevel(2 * (1 - ca.cos(y[0])) + y[1] ** 2, y, 0.5, [-1.0, -1.0], [1.0, 1.0], coords=M,
                                kind="reference", status="inconclusive")
    Y = np.random.default_rng(2).uniform(-1.5, 1.5, (20000, 2))
    X = Y @ M.T
    direct = (np.all(np.abs(Y) <= 1, 1)) & (2 * (1 - np.cos(Y[:, 0])) + Y[:, 1] ** 2 <= 0.5)
    assert np.array_equal(region.contains(X)[np.abs(2 * (1 - np.cos(Y[:, 0])) + Y[:, 1] ** 2 - 0.5) > 1e-9],
                          direct[np.abs(2 * (1 - np.cos(Y[:, 0])) + Y[:, 1] ** 2 - 0.5) > 1e-9])
    lo, hi = region.bounding_box()
    assert np.all(X[direct] >= lo) and np.all(X[direct] <= hi)
    back = certroa.load_region(region.save(tmp_path / "r.npz"))
    assert np.array_equal(back.contains(X), region.contains(X)) and np.allclose(back.coords, M)
    x = ca.vertcat(ca.SX.sym("x1"), ca.SX.sym("x2"))
    fx = ca.Function("v", [x], [region.expression_in(x)])
    np.testing.assert_allclose(np.array([float(fx(xi)) for xi in X[:20]]), region.value(X[:20]), rtol=1e-12)
