"""Proof records of the verifier's certificates: a verdict becomes the record of the region it proves (issue #14).

    rec = verifier_record(verdict, region)          # VerificationError unless `region` is what `verdict` proved

The record (`certroa.regions.proof`, kind "verifier", or "expression" for a user's V) states the claim of a
production verdict: the candidate's identity, the level c, the box D verified on (and whether D holds all of
`{V <= c}`), the exclusion set E (subject digest and state) and the strategy; its one child is E's record.  A
verdict of a system in linear coordinates (`systems.transform.linear_change`, x = T y) is recorded for the
parent x-system, with the coordinates (T, T^-1, the field's relative error and the y-system's fingerprint) in the
claim.  Before the record is returned it is checked against the region (`trust.check_record`): a region that is
not a subset of the proven set - e.g. the whole ellipse `{x^T P x <= c}` from a verdict on a box D that does
not contain it, the `verify_level(domain=far_away_box)` case - is refused.
"""

from __future__ import annotations

from certroa.errors import VerificationError
from certroa.regions.proof import ProofRecord, subject_digest
from certroa.regions.trust import Refused, check_record

_STATEMENT = ("grad V . f < 0 proven by the sound cell test on {x in D : V(x) <= c} outside the exclusion set E (a "
              "proven subset of the region of attraction around the equilibrium), with V > c proven on the faces "
              "of D unless D holds all of {V <= c}; so {x in D : V(x) <= c} lies in the region of attraction")
_DETAILS = ("n_cells", "n_proven", "n_proven_direct", "n_outside", "n_excluded", "depth_reached")


def verdict_claim(verdict, formula: str | None = None, kind: str = "verifier") -> dict:
    """The claim of a production verdict (`proof_kinds` docstring)."""
    coords = verdict.coordinates
    claim = {"statement": _STATEMENT + ("" if coords is None else "; V, D and E in the coordinates y, x = T y"),
             "candidate": verdict.candidate, "level": float(verdict.c), "domain": verdict.domain,
             "exclusion": verdict.exclusion, "strategy": verdict.strategy,
             "coordinates": None if coords is None else {"T": coords["T"], "T_inv": coords["T_inv"],
                                                         "field_rel_error": float(coords["field_rel_error"]),
                                                         "system": verdict.system}}
    if kind == "expression":
        claim["formula"] = formula
    return claim


def verifier_record(verdict, region, *, kind: str = "verifier", formula: str | None = None) -> ProofRecord:
    """The record of `region`, proven by `verdict` (module docstring).

    Raises:
        VerificationError: the verdict is not a production `verified` one, records no candidate, or `region` is
            not a subset of the set it proved (other V, higher level, a box outside D, other coordinates).
    """
    if verdict is None or not verdict.proven:
        raise VerificationError("only a verified verdict of the production cell test proves a region")
    if verdict.candidate is None or verdict.system is None or verdict.domain is None:
        raise VerificationError("the verdict does not record what it proved (candidate, system, domain); a candidate "
                                "needs identity() for its verdicts to become proven regions")
    coords = verdict.coordinates
    system = verdict.system if coords is None else coords.get("parent_fingerprint")
    if system is None:
        raise VerificationError("the verdict's system is in linear coordinates but does not record its parent "
                                "system (build it with certroa.systems.transform.linear_change)")
    details = {k: int(getattr(verdict, k)) for k in _DETAILS}
    details["settings"] = dict(verdict.settings)
    children = () if verdict.exclusion_record is None else (verdict.exclusion_record,)
    rec = ProofRecord(kind, system, subject_digest(region), verdict_claim(verdict, formula, kind), details, children)
    try:
        check_record(rec, region, system)
    except Refused as exc:
        raise VerificationError(f"the verdict does not prove region {region.name!r}: {exc}") from None
    return rec
