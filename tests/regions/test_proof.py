"""The proof record: frozen, versioned, JSON round trip, strict validation, exact digests, `check` semantics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from certroa.errors import ConfigError, RegionFileError
from certroa.regions import Ball, QuadraticSublevel, Union
from certroa.regions.proof import (
    SCHEMA,
    ProofRecord,
    array_digest,
    check,
    digest,
    float_digest,
    register_kind,
    subject_digest,
)

SYS_A, SYS_B = "a" * 64, "b" * 64


def _verifier_record(region, system=SYS_A, children=()):
    view = region.sublevel_set()
    exclusion = None if not children else {"type": "quadratic_sublevel", "subject": children[0].subject}
    claim = {"statement": "grad V . f < 0 on {V <= c} minus the exclusion", "level": float(region.c),
             "candidate": view["candidate"],
             "domain": {"lo": [-9.0, -9.0], "hi": [9.0, 9.0], "contains_sublevel": True},
             "exclusion": exclusion, "strategy": "production", "coordinates": None}
    return ProofRecord("verifier", system, subject_digest(region), claim, {"n_cells": 1234, "depth": 7}, children)


def test_json_round_trip_is_exact():
    region = QuadraticSublevel(np.eye(2), 0.1 + 0.2)
    child = _verifier_record(QuadraticSublevel(np.eye(2), 1e-3))
    rec = _verifier_record(region, children=(child,))
    back = ProofRecord.from_dict(json.loads(json.dumps(rec.to_dict())))
    assert back == rec and back.digest() == rec.digest() and hash(back) == hash(rec)
    assert back.claim["level"] == 0.1 + 0.2 and back.schema == SCHEMA == "certroa.proof/1"


def test_records_are_frozen():
    rec = _verifier_record(QuadraticSublevel(np.eye(2), 1.0))
    with pytest.raises(AttributeError):
        rec.kind = "union"
    with pytest.raises(TypeError):
        rec.claim["level"] = 1e9
    with pytest.raises(TypeError):
        rec.details["n_cells"] = 0


def _broken(**change):
    d = _verifier_record(QuadraticSublevel(np.eye(2), 1.0)).to_dict()
    for k, v in change.items():
        if v is KeyError:
            del d[k]
        else:
            d[k] = v
    return d


@pytest.mark.parametrize("change, message", [
    ({"schema": "certroa.proof/0"}, "schema"), ({"kind": "trust_me"}, "unknown kind"),
    ({"system": "ABC"}, "system"), ({"subject": "0" * 63}, "subject"), ({"extra": 1}, "unexpected keys"),
    ({"details": KeyError}, "missing keys"), ({"claim": {"statement": "x"}}, "claim lacks"),
    ({"claim": {"statement": "", "level": 1.0, "domain": None, "exclusion": None, "strategy": "p", "candidate": None,
                "coordinates": None}}, "statement"),
    ({"claim": {"statement": "x", "level": float("nan"), "domain": None, "exclusion": None, "strategy": "p",
                "candidate": None, "coordinates": None}}, "non-finite"),
    ({"children": [{"schema": SCHEMA}]}, "missing keys"), ({"children": "none"}, "children"),
])
def test_from_dict_is_strict(change, message):
    with pytest.raises(RegionFileError, match=message):
        ProofRecord.from_dict(_broken(**change))


def test_constructor_validates_too():
    with pytest.raises(ConfigError, match="not JSON-able"):
        ProofRecord("union", SYS_A, SYS_A, {"statement": "s", "x": object()})
    with pytest.raises(ConfigError, match="non-finite"):
        ProofRecord("union", SYS_A, SYS_A, {"statement": "s"}, {"c": float("inf")})


def test_new_kinds_register_their_claim_keys():
    register_kind("test_kind", {"target"})
    with pytest.raises(ConfigError, match="target"):
        ProofRecord("test_kind", SYS_A, SYS_A, {"statement": "s"})
    assert ProofRecord("test_kind", SYS_A, SYS_A, {"statement": "s", "target": "t"}).kind == "test_kind"


def test_digests_are_exact():
    x = np.array([[1.0, 2.0], [3.0, 4.0]])
    assert array_digest(x) == array_digest(x.copy()) == array_digest(x.astype(">f8"))  # byte order normalised
    assert array_digest(x) != array_digest(x.reshape(4)) != array_digest(x.astype(np.float32))
    y = x.copy()
    y[1, 1] = np.nextafter(4.0, 5.0)
    assert array_digest(y) != array_digest(x)
    assert float_digest(0.0) != float_digest(-0.0) and float_digest(0.1) != float_digest(np.nextafter(0.1, 1))
    assert digest({"a": 1.0, "b": "1.0"}) != digest({"a": "1.0", "b": 1.0}) == digest({"b": 1.0, "a": "1.0"})


def test_subject_is_the_set_not_its_labels():
    a = QuadraticSublevel(np.eye(2), 1.0, name="a", evidence={"x": 1})
    b = QuadraticSublevel(np.eye(2), 1.0, name="b", kind="reference", status="inconclusive")
    assert subject_digest(a) == subject_digest(b)
    assert subject_digest(QuadraticSublevel(np.eye(2), np.nextafter(1.0, 2))) != subject_digest(a)
    assert subject_digest(Ball(1.0, 2)) != subject_digest(QuadraticSublevel(np.eye(2), 1.0))
    assert subject_digest(Union([a])) == subject_digest(Union([b], name="u2"))


class _System:
    def __init__(self, fp):
        self.fingerprint = fp


def test_check_binds_the_record_to_its_set_and_system():
    region = QuadraticSublevel(np.eye(2), 0.5)
    assert not check(region) and "no proof record" in check(region).reason
    region.proof = _verifier_record(region)
    assert check(region) and not check(region).system_checked
    assert check(region, _System(SYS_A)).ok
    wrong = check(region, _System(SYS_B))
    assert not wrong and "another system" in wrong.reason
    moved = QuadraticSublevel(np.eye(2), 5e3)  # a hand-made large set with a copied record
    moved.proof = region.proof
    assert not check(moved) and "another set" in check(moved).reason


def test_check_walks_children_and_ignores_evidence():
    region = QuadraticSublevel(np.eye(2), 0.5)
    region.evidence["proof"] = _verifier_record(region).to_dict()
    assert not check(region)  # a record in the evidence is no record: only `proof` counts
    foreign_child = _verifier_record(QuadraticSublevel(np.eye(2), 1e-3), system=SYS_B)
    region.proof = _verifier_record(region, children=(foreign_child,))
    assert not check(region)  # the exclusion's record was made for another system than its parent
    assert "another system" in check(region).reason
    region.proof = {"schema": SCHEMA}
    assert not check(region) and "malformed" in check(region).reason


def test_union_record_needs_its_members_records():
    a, b = QuadraticSublevel(np.eye(2), 0.5), QuadraticSublevel(np.eye(2), 0.01)
    ra = _verifier_record(a)
    rb = ProofRecord("sep_taylor", SYS_A, subject_digest(b), {"statement": "ellipse in the ROA", "level": 0.01,
                                                              "radius": 0.1, "equilibrium_box": None, "B2": 1.0})
    u = Union([a, b])
    u.proof = ProofRecord("union", SYS_A, subject_digest(u), {"statement": "union of verified sets"}, {}, (ra, rb))
    assert check(u, _System(SYS_A))
    u.proof = ProofRecord("union", SYS_A, subject_digest(u), {"statement": "union"}, {}, (rb, ra))
    assert not check(u) and "member 0" in check(u).reason
