"""The `flow` proof record of a `FlowCertified` region (issue #14's `ProofRecord`, kind "flow").

    rec = flow_record(system, region, K, settings, step, n_core_targets, stats)

What it states (`claim`): the theorem of `integrate.py` ("for each box B there is one time t at which the
validated enclosure of the flow of all of B lies in a target, so B lies in the region of attraction"), the
validated step (`step`: class, Taylor `order`, `degree` of the set's dependence on the initial state), every
resolved `settings` number that changes what is proven, the core K (`core`: its type and subject digest), the
target list (`targets`: names; index `chain_target` = boxes proven in earlier rounds, i.e. of smaller `depth`,
when chaining), and `n_boxes`.  The subject digest covers the core's defining arrays and every box array (corners,
entry times, widths, targets, families, depths).  Its one child is K's own record, so the trust in K is checked
with the region (`certroa.regions.proof_kinds.flow`) and re-proven by `certroa recheck` (`recheck.py`, which
re-integrates every box).
"""

from __future__ import annotations

from certroa.errors import VerificationError
from certroa.regions.proof import ProofRecord, subject_digest
from certroa.regions.trust import Refused, check_record

STATEMENT = ("each box B of initial states was enclosed by validated Taylor integration (a-priori enclosures by the "
             "Picard operator, outward rounded) and at one time t the enclosure of the flow of all of B lies in a "
             "target: the core K (a proven subset of the region of attraction, the child record) or a box proven "
             "in an earlier round (smaller depth); so every box, and K, lies in the region of attraction")
_STATS = ("integrated", "proven", "rounds", "box_steps", "skipped_by_probe")


def flow_record(system, region, K, settings, step, n_core_targets: int, stats: dict) -> ProofRecord:
    """The record of `region` (an unlabelled `FlowCertified` over K), checked against it before it is returned.

    Args:
        system: the System the boxes were integrated for (its fingerprint).
        region: the FlowCertified whose boxes were proven.
        K: the verified core (its record becomes the child).
        settings: the resolved `FlowSettings` used.
        step: the validated step used (its class name is recorded).
        n_core_targets: number of entry tests of K (`targets_of(K)`); index `n_core_targets` is the chain.
        stats: the run's counts (`certify_flow`'s stats; no timings).
    Raises:
        VerificationError: K carries no record, or the record does not hold for the region.
    """
    if K.proof is None:
        raise VerificationError(f"the core {K.name!r} carries no proof record; a flow proof needs a proven K")
    names = list(region.evidence.get("targets", []))
    claim = {"statement": STATEMENT, "step": type(step).__name__, "order": int(settings.order),
             "degree": int(settings.degree), "settings": settings.to_dict(),
             "core": {"type": K.type_name, "subject": K.proof.subject},
             "targets": names, "chain_target": int(n_core_targets) if settings.chain else None,
             "n_boxes": int(region.n_boxes)}
    details = {k: int(stats[k]) for k in _STATS if k in stats}
    details["reasons"] = {k: int(v) for k, v in stats.get("reasons", {}).items()}
    rec = ProofRecord("flow", system.fingerprint, subject_digest(region), claim, details, (K.proof,))
    try:
        check_record(rec, region, system.fingerprint)
    except Refused as exc:
        raise VerificationError(f"the flow record does not hold for region {region.name!r}: {exc}") from None
    return rec
