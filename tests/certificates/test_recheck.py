"""`recheck` re-runs a region's proof from its claim: verified for a certroa certificate (and for an exported,
re-imported claim only through recheck), refuted for a forged record, inconclusive where it cannot decide."""

from __future__ import annotations

import numpy as np
import pytest

from certroa.certificates import certify_quadratic, lqr_matrix, sep_neighbourhood
from certroa.certificates.recheck import recheck
from certroa.cli import main
from certroa.errors import ConfigError, VerificationError
from certroa.regions import QuadraticSublevel, load_region
from certroa.regions.proof import ProofRecord, subject_digest
from certroa.regions.trust import check, require_verified
from certroa.systems import from_equations, load_case
from certroa.testing import assume_verified


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    case = tmp_path_factory.mktemp("case") / "pendulum.toml"  # a case file: region files record it
    case.write_text('[system]\nkind = "generic"\nequations = ["x2", "-sin(x1) - 0.5*x2"]\n')
    return load_case(case)


@pytest.fixture(scope="module")
def lqr(pendulum):
    return certify_quadratic(pendulum, lqr_matrix(pendulum), max_cells=100_000, rel_tol=0.25)


def test_a_certificate_is_re_proven_child_first(pendulum, lqr):
    res = recheck(lqr, pendulum)
    assert res.status == "verified" and res.exit_code == 0
    assert [k for k, _, _ in res.steps] == ["sep_taylor", "verifier"]
    assert res.region.kind == "verified" and check(res.region, pendulum).ok


def test_a_forged_record_is_refuted(pendulum, lqr):
    # a record written by hand for a 40 times larger level: well-formed and about its set, so `check` passes;
    # re-running the verifier finds states with Vdot >= 0
    big = QuadraticSublevel(lqr.P, 40 * lqr.c)
    claim = {**{k: v for k, v in lqr.proof.claim.items()}, "level": big.c}
    big.proof = ProofRecord("verifier", lqr.proof.system, subject_digest(big), claim, lqr.proof.details,
                            lqr.proof.children)
    big.kind = big.status = "verified"
    assert check(big, pendulum).ok  # integrity only: nothing is re-proven by check
    res = recheck(big, pendulum)
    assert res.status == "refuted" and res.exit_code == 1 and res.region is None


def test_an_exported_claim_is_verified_only_by_recheck(pendulum, lqr, tmp_path):
    claim = QuadraticSublevel(lqr.P, lqr.c, name="imported", proof=lqr.proof)  # kind reference, record kept
    with pytest.raises(VerificationError, match="not a proven"):
        require_verified(claim, pendulum)
    path = claim.save(tmp_path / "imported.npz", system=pendulum)
    assert load_region(path).kind == "reference"
    assert main(["recheck", str(path), "--out", str(tmp_path / "proven.npz")]) == 0
    proven = load_region(tmp_path / "proven.npz")
    assert proven.kind == "verified" and require_verified(proven, pendulum) is proven


def test_what_recheck_cannot_prove_is_inconclusive(pendulum, lqr):
    assert recheck(QuadraticSublevel(np.eye(2), 0.1), pendulum).status == "inconclusive"  # no record
    assumed = assume_verified(QuadraticSublevel(np.eye(2), 1e-4), pendulum, "a test's own argument")
    res = recheck(assumed, pendulum)
    assert res.status == "inconclusive" and "no recheck" in res.reason and res.exit_code == 3
    other = from_equations(["x2", "-sin(x1) - 0.4*x2"], name="pendulum_04")
    with pytest.raises(ConfigError, match="another system"):
        recheck(lqr, other)


def test_the_sep_neighbourhood_recheck_recomputes_the_taylor_bound(pendulum):
    E = sep_neighbourhood(pendulum)
    assert recheck(E, pendulum).status == "verified"
    bigger = QuadraticSublevel(E.P, 4 * E.c)  # the recorded radius does not hold a level 4x larger
    claim = {**{k: v for k, v in E.proof.claim.items()}, "level": bigger.c}
    bigger.proof = ProofRecord("sep_taylor", E.proof.system, subject_digest(bigger), claim, E.proof.details)
    bigger.kind = bigger.status = "verified"
    assert recheck(bigger, pendulum).status == "inconclusive"


def test_proofs_in_linear_coordinates_are_recorded_for_the_x_system(pendulum, tmp_path):
    from certroa.certificates import QuadraticCandidate, pulled_back_region, push_exclusion, verify_level
    from certroa.certificates.expression import verify_expression
    from certroa.systems import linear_change

    T = np.array([[1.0, 0.3], [0.0, 1.0]])
    ys = linear_change(pendulum, T)
    Ey = push_exclusion(ys, sep_neighbourhood(pendulum))  # a linear_image record for the y-system
    assert Ey.proof.kind == "linear_image" and check(Ey, ys).ok and not check(Ey, pendulum).ok
    y = ys.x_sym
    res = verify_expression(ys, y[0] ** 2 + y[1] ** 2 + 0.2 * y[0] * y[1], level=0.02, exclude=Ey)
    region = res.region  # the set in x (coords = T), its record for the x-system
    assert res.verified and region.kind == "verified" and np.array_equal(region.coords, T)
    assert check(region, pendulum).ok and region.proof.claim["coordinates"]["system"] == ys.fingerprint
    back = load_region(region.save(tmp_path / "e.npz", system=pendulum))
    assert [k for k, _, _ in recheck(back, pendulum).steps] == ["sep_taylor", "linear_image", "expression"]
    assert recheck(back, pendulum).status == "verified"
    Py = T.T @ lqr_matrix(pendulum) @ T
    q = pulled_back_region(ys, Py, verify_level(ys, QuadraticCandidate(Py), 0.05, exclude=Ey), method="pb",
                           exclude=Ey)
    assert q.kind == "verified" and check(q, pendulum).ok and recheck(q, pendulum).status == "verified"
