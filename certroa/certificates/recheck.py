"""`recheck(region, system)`: re-run the proof a region's record claims, from the claim itself (issue #14).

    res = recheck(load_region("runs/case1/regions/lqr.npz"), load_case("case1"))
    res.status, res.reason, res.steps, res.region          # verified | refuted | inconclusive

`check` (`certroa.regions.trust`) only says that a record is well-formed and about this set and system; `recheck`
proves it again, child first, with the numbers the claim records:

* verifier / expression: the exclusion set is rebuilt from the claim and rechecked, then `verify_level` runs with
  the recorded candidate (P from the claim; the network or expression from the region), level, domain box (none
  when the box held all of `{V <= c}`), exclusion and verifier settings, on the system or, with coordinates, on
  `linear_change(system, T)` (its fingerprint must be the recorded one); a quadratic mapped back to x is
  recomputed (`pull_back_quadratic`) and must be the region's P and c exactly.
* sep_taylor: the Taylor bound is recomputed for the region's P at the recorded radius (`taylor_margin`,
  `radius_bound`, `inscribed_level`): the radius must be within r* and the region's level within the inscribed one.
* union: every member; linear_image: the source set, then the pushed ellipsoid recomputed exactly.

Status: verified when every step is re-proven; refuted when the verifier finds a counterexample or the record does
not hold for this set; inconclusive otherwise (budget, another kind without a recheck - `register_recheck` adds
one -, a recomputation that differs in round-off).  A region of kind reference carrying a record (an exported and
re-imported file) becomes verified only through `res.region`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from certroa.errors import ConfigError
from certroa.regions.proof_kinds import region_from_state
from certroa.regions.trust import check

EXIT_CODES = {"verified": 0, "refuted": 1, "inconclusive": 3}
_RECHECKERS: dict = {}


@dataclass
class RecheckResult:
    """`status`, `reason`, `steps` `[(kind, status, reason), ...]` (children first), `region` (the region
    labelled verified when re-proven, else None)."""

    status: str
    reason: str
    steps: list = field(default_factory=list)
    region: object = None

    @property
    def exit_code(self) -> int:
        """CLI exit code: 0 verified, 1 refuted, 3 inconclusive."""
        return EXIT_CODES[self.status]


class Context:
    """The systems met on the way (by fingerprint) and the steps done."""

    def __init__(self, system):
        self.systems = {system.fingerprint: system}
        self.steps: list = []


def register_recheck(kind: str, fn) -> None:
    """Re-run records of `kind`: `fn(record, region, system, ctx) -> (status, reason)`; `ctx.systems` maps the
    fingerprints met so far to their Systems, and `run(child, child_region, child_system, ctx)` rechecks a child."""
    _RECHECKERS[kind] = fn


def run(record, region, system, ctx: Context) -> tuple[str, str]:
    """Recheck one record (and, through its kind's function, its children); records the step."""
    fn = _RECHECKERS.get(record.kind)
    if fn is None:
        out = ("inconclusive", f"no recheck is known for proof kind {record.kind!r}")
    elif record.system != system.fingerprint:
        out = ("refuted", f"the {record.kind} record was made for another system")
    else:
        out = fn(record, region, system, ctx)
    ctx.steps.append((record.kind, *out))
    return out


def recheck(region, system) -> RecheckResult:
    """Re-run the proof of `region` for `system` (module docstring).

    Raises:
        ConfigError: the region's record was made for another system (pass the case it was made for).
    """
    rec = region.proof
    if rec is None:
        return RecheckResult("inconclusive", f"region {region.name!r} carries no proof record: nothing to re-run")
    if rec.system != system.fingerprint:
        raise ConfigError(f"the region's proof was made for another system (fingerprint {rec.system[:12]}...), not "
                          f"{system.name!r} ({system.fingerprint[:12]}...); pass the case it was made for")
    ctx = Context(system)
    held = check(region, system)
    if not held.ok:
        return RecheckResult("refuted", f"the record does not hold for this region: {held.reason}",
                             [(rec.kind, "refuted", held.reason)])
    status, reason = run(rec, region, system, ctx)
    out = None
    if status == "verified":
        from certroa.regions.base import Region

        meta, arrays = region.state()
        out = Region.from_state({**meta, "kind": "verified", "status": "verified"}, arrays)
        out.origin = system.identity()
    return RecheckResult(status, reason, ctx.steps, out)


def worst(results) -> tuple[str, str]:
    """The combined outcome of several steps: refuted beats inconclusive beats verified."""
    results = list(results)
    for status in ("refuted", "inconclusive"):
        for st, why in results:
            if st == status:
                return st, why
    return "verified", "every step re-proven"


def rebuilt(state, record):
    """A region of a claim (an exclusion, a source set) with its record attached (kind reference until rechecked)."""
    r = region_from_state(state)
    r.proof = record
    return r


def relabel(region) -> None:
    """Label a rechecked child verified, so the verifier accepts it as its exclusion set."""
    region.kind = region.status = "verified"


def same(a, b) -> bool:
    return np.array_equal(np.asarray(a, float), np.asarray(b, float))


# the built-in kinds' rechecks (each registers itself); imported last: they use the names above
from certroa.certificates import recheck_kinds  # noqa: E402, F401
