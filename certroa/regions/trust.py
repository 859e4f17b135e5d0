"""The one place that decides whether a region may be trusted as a proven subset of a system's ROA (issue #14).

    check(region, system)             -> ProofCheck(ok, reason, system_checked)      never raises
    require_verified(region, system)  -> region, or VerificationError naming why not and the fix

Every trust site calls these, never the `kind` label alone: the verifier's exclusion set, the oracle's
`safe_region`, the expansion's core, the pipeline's choice of a core, `certroa check` and the results files.

`check` reads the record (`region.proof`, a `ProofRecord`) and walks its tree with `check_record`: each record
must be about its set (subject digest) when the set is known, and made for the system it is checked against
(fingerprint); then its kind's validator (`proof.register_kind(kind, ..., validator)`) checks the kind's own
rules and its children, each against the set and system it must be about: a union's children are its members'
records, in order; a verifier record's one child is its exclusion set's record (the set rebuilt from the claim);
a record in linear coordinates names the system its child was made for.  A kind without a validator has every
child checked as a record of the same system.  Nothing is re-proven here (cheap; a record can be written by hand,
there is no signature): `certroa recheck` re-runs the proof.  Without `system` only the record's integrity and
subject are checked (`ProofCheck.system_checked` is False).
"""

from __future__ import annotations

from dataclasses import dataclass

from certroa.errors import RegionFileError, VerificationError


class Refused(Exception):
    """Raised by a validator: the record does not support the trust asked of it (`str(exc)` says why)."""


@dataclass(frozen=True)
class ProofCheck:
    """Outcome of `check`: `ok`, `reason` (what failed, or what was checked), `system_checked`."""

    ok: bool
    reason: str
    system_checked: bool

    def __bool__(self) -> bool:
        return self.ok


def record_of(region):
    """The region's record (`region.proof`, a ProofRecord, or its dict form), or None."""
    from certroa.regions.proof import ProofRecord

    rec = getattr(region, "proof", None)
    if rec is None or isinstance(rec, ProofRecord):
        return rec
    return ProofRecord.from_dict(rec)


def check_record(record, region=None, fingerprint: str | None = None) -> None:
    """Check one record of a tree (module docstring); raises `Refused`.

    Args:
        record: the ProofRecord.
        region: the set it must be about (subject digest), or None when not known here.
        fingerprint: the system fingerprint it must be made for, or None (then not checked).
    """
    from certroa.regions.proof import subject_digest, validator_of

    if region is not None and record.subject != subject_digest(region):
        raise Refused(f"the {record.kind} record is about another set (subject digest differs)")
    if fingerprint is not None and record.system != fingerprint:
        raise Refused(f"the {record.kind} record was made for another system (fingerprint {record.system[:12]}..., "
                      f"expected {fingerprint[:12]}...)")
    (validator_of(record.kind) or same_system_children)(record, region, record.system)


def same_system_children(record, region, fingerprint: str) -> None:
    """The default validator: every child is a record of the same system (its set not known here)."""
    for child in record.children:
        check_record(child, None, fingerprint)


def check(region, system=None) -> ProofCheck:
    """Does `region` carry a well-formed proof record of itself (for `system`)?  Module docstring."""
    checked = system is not None
    name = getattr(region, "name", "?")
    try:
        rec = record_of(region)
    except RegionFileError as exc:
        return ProofCheck(False, f"malformed proof record: {exc}", checked)
    if rec is None:
        return ProofCheck(False, f"region {name!r} carries no proof record", checked)
    try:
        check_record(rec, region, system.fingerprint if checked else None)
    except Refused as exc:
        return ProofCheck(False, str(exc), checked)
    return ProofCheck(True, f"{rec.kind} record of this set" + (" for this system" if checked else ""), checked)


def require_verified(region, system, role: str = "region"):
    """`region` if it is a proven subset of `system`'s ROA (kind verified and `check` passes), else
    VerificationError; `role` names the use in the message (e.g. "exclude", "safe_region", "the core")."""
    from certroa.regions.base import Region

    if not isinstance(region, Region):
        raise VerificationError(f"{role} must be a certroa Region, got {type(region).__name__}")
    name = region.name
    fix = ("use a region a certroa prover made for this system (sep_neighbourhood, certify_quadratic, "
           "certify_neural, certroa.verify), or re-prove a loaded one with `certroa recheck`")
    if region.kind != "verified" or region.status != "verified":
        raise VerificationError(f"{role} {name!r} is not a proven (verified) set (kind {region.kind!r}, status "
                                f"{region.status!r}); {fix}")
    if system is not None and region.n != system.n:
        raise VerificationError(f"{role} {name!r} lives in R^{region.n}, the system {system.name!r} in R^{system.n}")
    res = check(region, system)
    if not res.ok:
        raise VerificationError(f"{role} {name!r} cannot be trusted: {res.reason}; {fix}")
    return region
