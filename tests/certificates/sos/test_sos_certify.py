"""`certify_sos`: proposals proven by the shared verifier on the original field, then checked by the soundness
battery (oracle labels of uniform region samples, and the sampled decrease at the proven level)."""

import casadi as ca
import numpy as np
import pytest

import certroa
from certroa.certificates import sep_neighbourhood
from certroa.certificates.expression import ExpressionCandidate
from certroa.certificates.sos import SOSSettings, certify_sos
from certroa.settings import EvaluationSettings
from certroa.systems import generic
from certroa.testing import check_certifier, region_samples, sampled_lie

FAST = SOSSettings(degree=2, iterations=2, bisection_steps=4, verify_max_cells=100_000, verify_rel_tol=0.1,
                   box_levels=(1.5,))


def cubic():
    """`x1' = -x1 + x1^3, x2' = -x2 + x1 x2`: the ROA is the strip |x1| < 1 (x1 = +-1 are equilibria)."""
    return generic(lambda x: ca.vertcat(-x[0] + x[0] ** 3, -x[1] + x[0] * x[1]), 2, name="cubic",
                   evaluation=EvaluationSettings(window=1.0))


def reversed_van_der_pol():
    """`x1' = -x2, x2' = x1 + (x1^2 - 1) x2`: the ROA is bounded by the unstable limit cycle (|x1| < 2.01)."""
    return generic(lambda x: ca.vertcat(-x[1], x[0] + (x[0] ** 2 - 1) * x[1]), 2, name="vdp",
                   evaluation=EvaluationSettings(window=2.5))


def assert_battery(system, region, n=2000):
    """0 unstable among n oracle-labelled uniform samples, and Vdot < 0 at samples of the region minus E."""
    assert region.kind == "verified" and region.status == "verified"
    report = check_certifier(system, region, n=n, n_boundary=n // 4, seed=0)  # 0 unstable, kind rules, round trip
    E = sep_neighbourhood(system)
    Z, lie = sampled_lie(system, ExpressionCandidate(system, region.expr), region_samples(region, n, seed=1), E)
    assert Z.shape[0] > 0.9 * n and np.sum(lie >= 0) == 0
    return report


def test_sos_proposal_decreases_on_its_level_set():
    """The SOS step alone (a proposal, not a proof): on samples of {V <= 1}, V >= 0 and Vdot < 0 away from 0."""
    from certroa.certificates.sos import propose_sos

    system = cubic()
    R, res, _, _ = propose_sos(system, SOSSettings(degree=2, iterations=0, bisection_steps=4))
    assert res.status == "ok" and res.sizes["largest_gram"] == res.sizes["gram"]["decrease"]
    X = np.random.default_rng(0).uniform(-1.2, 1.2, (20_000, 2))
    Z = R.z_numpy(X)
    v = res.V(Z)
    vdot = sum(res.V.diff(i)(Z) * R.F[i](Z) for i in range(R.k))
    inside = (v <= 1) & (np.linalg.norm(X, axis=1) > 1e-2)
    assert inside.mean() > 0.3 and np.all(v >= -1e-9) and np.all(vdot[inside] < 0)


@pytest.mark.slow
def test_polynomial_system_with_known_roa():
    system = cubic()
    region = certify_sos(system, settings=FAST)
    assert region.kind == "verified"
    sos = region.evidence["sos"]
    assert sos["recast"]["angles"] == 0 and sos["sizes"]["largest_gram"] >= 1
    # inside the true ROA |x1| < 1 (a sound region cannot cross the equilibria x1 = +-1) and most of the window
    X = np.random.default_rng(0).uniform(-1, 1, (50_000, 2))
    inside = region.contains(X)
    assert np.all(np.abs(X[inside, 0]) < 1) and inside.mean() > 0.6
    assert region.contains(np.array([[0.9, 0.0], [-0.9, 0.0]])).all()


def test_too_large_a_program_is_reported_not_run():
    region = certify_sos(cubic(), settings=SOSSettings(degree=4, max_gram=5))
    assert region.kind == "reference" and region.status == "inconclusive"
    sos = region.evidence["sos"]
    assert sos["status"] == "too_large" and sos["sdp_solves"] == 0 and sos["sizes"]["largest_gram"] > 5


@pytest.mark.slow
def test_reversed_van_der_pol_passes_the_battery():
    system = reversed_van_der_pol()
    region = certify_sos(system, settings=SOSSettings(degree=2, iterations=4))
    assert_battery(system, region)
    assert region.contains(np.array([[1.0, 0.0], [0.0, 1.0]])).all()


@pytest.mark.slow
def test_case1_sos_passes_the_battery():
    system = certroa.load_case("case1")
    region = certify_sos(system, settings=SOSSettings(degree=2, iterations=4))
    assert_battery(system, region)
    # the proven set is a component of {V <= c} on the original trigonometric field, not a copy at 2 pi
    assert region.contains(np.zeros((1, 2)))[0] and not region.contains(np.array([[2 * np.pi, 0.0]]))[0]
    # the record (an expression record) re-proves through `certroa recheck`
    from certroa.certificates.recheck import recheck

    assert region.proof.kind == "expression"
    res = recheck(region, system)
    assert res.status == "verified", res.steps
