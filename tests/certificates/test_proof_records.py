"""Issue #14 (d): "verified" is a proof record, not a label.  Each test is built from the issue's example and failed
on the code before the records were attached.

* a hand-made `QuadraticSublevel(np.eye(2), 1e4)` as `exclude` made `certify_quadratic` return a verified level on
  reversed Van der Pol whose boundary diverges;
* `verify_level(..., domain=far_away_box)` is vacuously verified and `certificate_region` turned it into a
  verified ellipse;
* a region file whose P was changed after it was written loaded as verified;
* a region checked against another case of the same n was trusted.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from certroa.certificates import (
    QuadraticCandidate,
    certificate_region,
    certify_quadratic,
    lqr_matrix,
    sep_neighbourhood,
    verify_level,
)
from certroa.certificates.records import verifier_record
from certroa.errors import ConfigError, RegionFileError, VerificationError
from certroa.oracle import SimulationOracle
from certroa.regions import QuadraticSublevel, Union, load_region
from certroa.regions.trust import check, require_verified
from certroa.systems import from_equations


@pytest.fixture(scope="module")
def vdp():
    """Van der Pol in reversed time: the origin is stable, its ROA is bounded by the unstable limit cycle
    (|x| about 2): states outside diverge."""
    return from_equations(["-x2", "x1 - (1 - x1**2)*x2"], name="reversed_vdp")


@pytest.fixture(scope="module")
def lqr(vdp):
    return certify_quadratic(vdp, lqr_matrix(vdp), max_cells=100_000, rel_tol=0.25)


def test_a_hand_made_exclusion_never_yields_a_verified_level(vdp):
    handmade = QuadraticSublevel(np.eye(2), 1e4)  # contains the limit cycle: nothing outside it converges
    assert handmade.kind == "reference" and handmade.proof is None  # a hand-made set proves nothing
    X = np.array([[3.0, 0.0], [0.0, 3.0]])  # inside the hand-made set, outside the ROA
    assert np.all(handmade.contains(X)) and np.all(SimulationOracle(vdp).label(X).labels == 0)
    with pytest.raises(VerificationError, match="not a proven"):
        certify_quadratic(vdp, np.eye(2), exclude=handmade, max_cells=20_000)
    # labelled verified by hand, with the record of another set (the SEP neighbourhood's): still refused
    E = sep_neighbourhood(vdp)
    forged = QuadraticSublevel(np.eye(2), 1e4)
    forged.proof, forged.kind, forged.status = E.proof, "verified", "verified"
    with pytest.raises(VerificationError, match="another set"):
        certify_quadratic(vdp, np.eye(2), exclude=forged, max_cells=20_000)
    with pytest.raises(ConfigError, match="proof record"):
        QuadraticSublevel(np.eye(2), 1e4, kind="verified", status="verified")


def test_the_proven_certificate_carries_its_record(vdp, lqr):
    assert lqr.kind == "verified" and check(lqr, vdp).ok
    rec = lqr.proof
    assert rec.kind == "verifier" and rec.system == vdp.fingerprint and rec.claim["strategy"] == "production"
    assert rec.claim["level"] == lqr.c and rec.claim["domain"]["contains_sublevel"]
    assert [c.kind for c in rec.children] == ["sep_taylor"]  # the exclusion's own proof
    assert rec.claim["exclusion"]["subject"] == rec.children[0].subject
    assert np.array_equal(rec.claim["candidate"]["P"], lqr.P)


def test_a_verdict_on_a_far_away_box_never_becomes_a_verified_region(vdp, lqr):
    E = sep_neighbourhood(vdp)
    c = 50 * lqr.c  # {V <= c} holds states outside the ROA (beyond the limit cycle)
    far = (np.array([60.0, 60.0]), np.array([70.0, 70.0]))  # V > c on all of it: the claim there is vacuous
    v = verify_level(vdp, QuadraticCandidate(lqr.P), c, exclude=E, domain=far)
    assert v.proven and not v.domain["contains_sublevel"] and v.domain["lo"] == [60.0, 60.0]
    with pytest.raises(VerificationError, match="does not contain all of"):
        certificate_region(lqr.P, v, method="far")
    # the same level on the candidate's own box is the real claim, and it fails
    own = verify_level(vdp, QuadraticCandidate(lqr.P), c, exclude=E)
    assert not own.verified


def test_a_verdict_proves_only_its_own_candidate_and_level(vdp, lqr):
    E = sep_neighbourhood(vdp)
    v = verify_level(vdp, QuadraticCandidate(lqr.P), lqr.c, exclude=E)
    assert v.proven
    with pytest.raises(VerificationError, match="not the candidate"):
        verifier_record(v, QuadraticSublevel(2 * lqr.P, lqr.c))
    with pytest.raises(VerificationError, match="exceeds the proven level"):
        verifier_record(v, QuadraticSublevel(lqr.P, 2 * lqr.c))
    assert verifier_record(v, QuadraticSublevel(lqr.P, 0.5 * lqr.c)).kind == "verifier"  # a subset is proven


def test_a_tampered_region_file_is_refused_on_load(lqr, vdp, tmp_path):
    path = lqr.save(tmp_path / "lqr.npz", system=vdp)
    back = load_region(path)
    assert back.kind == "verified" and check(back, vdp).ok and back.proof == lqr.proof
    with np.load(path, allow_pickle=False) as z:
        meta, arrays = str(z["__meta__"]), {k: z[k] for k in z.files if k != "__meta__"}
    P = arrays["P"].copy()
    P[0, 0] = np.nextafter(P[0, 0], 0.0)  # one ulp smaller: a larger set
    np.savez_compressed(tmp_path / "tampered.npz", __meta__=np.array(meta), **{**arrays, "P": P})
    with pytest.raises(RegionFileError, match="another set"):
        load_region(tmp_path / "tampered.npz")
    doc = json.loads(meta)
    doc["proof"] = None  # the record dropped, the label kept
    np.savez_compressed(tmp_path / "unproven.npz", __meta__=np.array(json.dumps(doc)), **arrays)
    with pytest.raises(RegionFileError, match="no proof record"):
        load_region(tmp_path / "unproven.npz")
    doc = json.loads(meta)
    doc["proof"]["schema"] = "certroa.proof/0"
    np.savez_compressed(tmp_path / "schema.npz", __meta__=np.array(json.dumps(doc)), **arrays)
    with pytest.raises(RegionFileError, match="schema"):
        load_region(tmp_path / "schema.npz")


def test_a_region_is_refused_for_another_system_of_the_same_dimension(lqr, vdp):
    pendulum = from_equations(["x2", "-sin(x1) - 0.5*x2"], name="pendulum")
    assert pendulum.n == vdp.n and pendulum.fingerprint != vdp.fingerprint
    res = check(lqr, pendulum)
    assert not res.ok and "another system" in res.reason
    with pytest.raises(VerificationError, match="another system"):
        require_verified(lqr, pendulum)
    with pytest.raises(ConfigError, match="another system"):
        SimulationOracle(pendulum).label(np.zeros((1, 2)) + 0.01, safe_region=lqr)
    with pytest.raises(VerificationError, match="another system"):
        verify_level(pendulum, QuadraticCandidate(np.eye(2)), 1e-3, exclude=lqr)


def test_a_verified_union_needs_its_members_records(vdp, lqr):
    E = sep_neighbourhood(vdp)
    u = Union.of_verified([lqr, E], vdp, name="both")
    assert u.kind == "verified" and check(u, vdp).ok
    assert [c.kind for c in u.proof.children] == ["verifier", "sep_taylor"]
    with pytest.raises(VerificationError, match="union member 1"):
        Union.of_verified([lqr, QuadraticSublevel(np.eye(2), 1e-3)], vdp)
    swapped = Union([E, lqr])
    swapped.proof = u.proof  # same members in another order: the record is about another set
    assert not check(swapped, vdp).ok


def test_default_kinds_are_reference(vdp):
    from certroa.certificates.expression import ExpressionSublevel
    from certroa.certificates.neural import NeuralSublevel
    from certroa.certificates.neural.network import NetworkArrays

    net = NetworkArrays((np.ones((3, 2)), np.ones((1, 3))), (np.zeros(3), np.zeros(1)), 0.1)
    x = vdp.x_sym
    for region in (NeuralSublevel(net, 1.0, -np.ones(2), np.ones(2)), QuadraticSublevel(np.eye(2), 1.0),
                   ExpressionSublevel(x[0] ** 2 + x[1] ** 2, x, 1.0, -np.ones(2), np.ones(2))):
        assert region.kind == "reference" and region.proof is None and not check(region).ok
