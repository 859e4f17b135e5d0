"""The `flow` proof record: a certified flow region is verified through its record (child: K's record), a set
made by hand is a reference, a record cannot move to other boxes or chain a first-round box, the CLI's `recheck`
re-integrates every box (a forged box is not re-proven), and trust in K goes through `certroa.regions.trust`."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from certroa.certificates import sep_neighbourhood
from certroa.certificates.flow import FlowCertified, FlowSettings, certify_flow, targets_of
from certroa.certificates.recheck import recheck
from certroa.errors import VerificationError
from certroa.regions import load_region
from certroa.regions.proof import ProofRecord, subject_digest
from certroa.regions.trust import check, require_verified
from certroa.systems import generic, load_case

SETTINGS = FlowSettings(t_max=20.0, point_width=0.05, point_depth=1, width_limit=1.0, domain=6.0, window=1.0)
POINTS = np.array([[0.4, 0.3], [-0.5, 0.2], [0.2, -0.6], [0.8, 0.8]])


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    case = tmp_path_factory.mktemp("case") / "pendulum.toml"
    case.write_text('[system]\nkind = "generic"\nequations = ["x2", "-sin(x1) - 0.5*x2"]\n')
    return load_case(case)


@pytest.fixture(scope="module")
def K(pendulum):
    return sep_neighbourhood(pendulum)


@pytest.fixture(scope="module")
def region(pendulum, K):
    return certify_flow(pendulum, K, SETTINGS, slices=None, points=POINTS, progress=False)


def forged(region, boxes, claim=None):
    """`region`'s record rewritten by hand for other boxes (about them: `check` sees a well-formed record)."""
    out = FlowCertified(region.core, boxes, evidence=region.evidence)
    rec = region.proof
    out.proof = ProofRecord("flow", rec.system, subject_digest(out), {**rec.claim, **(claim or {}),
                                                                      "n_boxes": int(boxes["lo"].shape[0])},
                            rec.details, rec.children)
    out.kind = out.status = "verified"
    return out


def test_certified_region_carries_a_flow_record(pendulum, K, region):
    rec = region.proof
    assert region.kind == "verified" and region.n_boxes >= 3 and rec.kind == "flow"
    assert rec.children == (K.proof,) and rec.claim["core"]["subject"] == subject_digest(K)
    assert rec.claim["degree"] == 2 and rec.claim["settings"] == SETTINGS.resolve(pendulum).to_dict()
    assert check(region, pendulum).ok and require_verified(region, pendulum) is region
    assert len(targets_of(region, pendulum)) == 2          # usable as K of a later run: K's test, then its boxes


def test_hand_made_and_unrecorded_flow_regions_are_references(pendulum, region, tmp_path):
    bare = FlowCertified(region.core, region.boxes)
    assert bare.kind == "reference" and bare.proof is None
    with pytest.raises(VerificationError, match="not a proven"):
        require_verified(bare, pendulum)
    back = load_region(bare.save(tmp_path / "bare.npz"))
    assert back.kind == "reference"
    kept = load_region(region.save(tmp_path / "flow.npz", system=pendulum))
    assert kept.kind == "verified" and check(kept, pendulum).ok and kept.core.proof == region.core.proof


def test_record_is_bound_to_its_boxes(pendulum, region):
    moved = FlowCertified(region.core, {**region.boxes, "lo": region.boxes["lo"] - 1e-3}, evidence=region.evidence)
    moved.proof = region.proof
    res = check(moved, pendulum)
    assert not res.ok and "subject" in res.reason


def test_a_first_round_box_cannot_chain(pendulum, region):
    chain = region.proof.claim["chain_target"]
    boxes = {**region.boxes, "target": np.full(region.n_boxes, chain), "depth": np.zeros(region.n_boxes, int)}
    res = check(forged(region, boxes), pendulum)
    assert not res.ok and "earlier round" in res.reason


def test_core_must_carry_its_own_record(pendulum, region):
    other = sep_neighbourhood(pendulum)
    other.proof = None
    with pytest.raises(VerificationError, match="not a proven|no proof record|needs"):
        certify_flow(pendulum, other, SETTINGS, slices=None, points=POINTS[:1], progress=False)


def test_recheck_re_integrates_every_box(pendulum, region):
    res = recheck(region, pendulum)
    assert res.status == "verified", res.reason
    assert [k for k, _, _ in res.steps] == ["sep_taylor", "flow"] and "re-integrated" in res.reason


def test_recheck_does_not_re_prove_a_forged_box(pendulum, region):
    # the saddle (pi, 0) with a small box around it: never enters K; the record is rewritten for it by hand
    lo = np.vstack([region.boxes["lo"], [[np.pi - 0.01, -0.01]]])
    hi = np.vstack([region.boxes["hi"], [[np.pi + 0.01, 0.01]]])
    boxes = {k: np.concatenate([v, v[:1]]) for k, v in region.boxes.items() if k not in ("lo", "hi")}
    fake = forged(region, {**boxes, "lo": lo, "hi": hi})
    assert check(fake, pendulum).ok                      # integrity only: check re-proves nothing
    res = recheck(fake, pendulum)
    assert res.status == "inconclusive" and f"box {region.n_boxes}" in res.reason and res.region is None


def test_cli_recheck_of_a_saved_flow_region(pendulum, region, tmp_path, capsys):
    from certroa.cli import main

    path = region.save(tmp_path / "flow.npz", system=pendulum)
    assert main(["recheck", str(path)]) == 0
    assert "re-integrated" in capsys.readouterr().out


def test_flow_targets_check_the_core_against_the_system(pendulum, region):
    """A flow region as K of a later run: K's entry test, then its boxes; for another system its core is refused
    (the core's record names the pendulum's fingerprint)."""
    from certroa.certificates.flow.targets import BoxTarget

    out = region.flow_targets(pendulum)
    assert len(out) == 2 and isinstance(out[1], BoxTarget) and out[1].name == f"{region.name}_boxes"
    assert np.array_equal(out[1].index.lo, region.boxes["lo"])
    other = generic(lambda x: [x[1], -ca.sin(x[0]) - 0.4 * x[1]], 2, name="other")
    with pytest.raises(VerificationError, match="another system"):
        region.flow_targets(other)
