"""The built-in proof kinds: the claim keys each must state and the validator `check` runs on it (`trust.py`).

    verifier / expression   `grad V . f < 0` proven by the adaptive-cell verifier on `{x in D : V(x) <= c}` minus
                            an exclusion set E (`certificates/verifier.py`); expression: V given by a user.
        claim: candidate {type quadratic | neural | expression, digest, (P for a quadratic; bounds, the cell-bound
               strategy, for a neural V)}, level c, domain {lo, hi, contains_sublevel}, exclusion None |
               {type, subject, state}, strategy "production",
               coordinates None | {T, T_inv, field_rel_error, system} (proof in y, x = T y; `system` is the
               y-system's fingerprint), (expression: formula).
        child: E's record (one, about the set rebuilt from `exclusion.state`, for the y-system with coordinates).
        the region: a sublevel set (`Region.sublevel_set()`) of the same candidate, level <= c, and inside the
            proven set: `contains_sublevel` (D holds all of `{V <= c}`) or its box inside D; with coordinates,
            the same coordinates, or a quadratic mapped back to x (its numbers are for `recheck`).
    sep_taylor              the SEP neighbourhood's Taylor proof (`sep_neighbourhood.py`): claim level, radius,
                            equilibrium_box, B2; no children; the region is the quadratic set `{x^T P x <= level}`.
    union                   one child per member, in order, each about its member.
    linear_image            a proven set of the x-system mapped to y (`x = T y`, `quadratic/coordinates.py`):
                            claim T, T_inv, source {type, subject, state}, source_system; child: the source's
                            record, about the rebuilt source, for `source_system`.
    flow                    boxes proven by validated integration into a core K (`certificates/flow/record.py`):
                            claim step, order, degree, settings, core {type, subject}, targets, chain_target,
                            n_boxes; one child: K's record, about the region's core.  The region is a
                            `flow_certified` with as many boxes; box targets index the targets; a box that entered
                            the chain (boxes of earlier rounds) has depth >= 1; corners finite with lo <= hi.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from certroa.regions.proof import PRODUCTION, register_kind
from certroa.regions.trust import Refused, check_record


def plain(v):
    """A frozen claim value (mappingproxy, tuples) as plain dicts and lists."""
    if isinstance(v, Mapping):
        return {k: plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    return v


def region_state(region) -> dict:
    """The JSON-able state of a small region (an exclusion set) for a claim: type, n, params, exact arrays."""
    from certroa.regions.proof import canonical_params

    params, arrays = region._arrays()
    params = {k: (np.asarray(v).tolist() if isinstance(v, np.ndarray) else v)
              for k, v in canonical_params(params).items()}
    return {"type": region.type_name, "n": int(region.n), "params": params,
            "arrays": {k: {"dtype": np.asarray(a).dtype.str, "shape": list(np.shape(a)),
                           "data": np.asarray(a).reshape(-1).tolist()} for k, a in arrays.items()}}


def region_from_state(state):
    """The region of `region_state` (kind reference: its record is checked separately)."""
    from certroa.regions.base import Region

    state = plain(state)
    try:
        arrays = {k: np.asarray(a["data"], dtype=np.dtype(a["dtype"])).reshape(a["shape"])
                  for k, a in state["arrays"].items()}
        meta = {"type": state["type"], "n": int(state["n"]), "name": "exclusion", "kind": "reference",
                "status": "inconclusive", "evidence": {}, "params": state["params"]}
        return Region.from_state(meta, arrays)
    except (KeyError, TypeError, ValueError) as exc:
        raise Refused(f"the claim's exclusion state cannot be rebuilt ({exc})") from None


def _same(a, b) -> bool:
    return np.array_equal(np.asarray(plain(a), float), np.asarray(plain(b), float))


def _matches(region, claim, kind: str) -> None:
    """The region is a subset of the set the verifier proved (module docstring)."""
    view = region.sublevel_set()
    if view is None:
        raise Refused(f"a {kind} record proves a sublevel set; region {region.name!r} is a {region.type_name}")
    coords, cand = claim.get("coordinates"), claim["candidate"]
    if coords is not None and view.get("coords") is None:
        if view["candidate"]["type"] != "quadratic" or cand["type"] != "quadratic":
            raise Refused("a proof in other coordinates holds for this region only in those coordinates")
        return  # a quadratic mapped back to x (`pull_back_quadratic`); `recheck` recomputes its numbers
    if (coords is None) != (view.get("coords") is None) or (coords is not None and not _same(coords["T"],
                                                                                               view["coords"])):
        raise Refused("the region and the proof are in different coordinates")
    if view["candidate"]["type"] != cand["type"] or view["candidate"]["digest"] != cand["digest"]:
        raise Refused("the region's V is not the candidate the verifier proved (digest differs)")
    if not view["level"] <= claim["level"]:
        raise Refused(f"the region's level {view['level']!r} exceeds the proven level {claim['level']!r}")
    dom = claim["domain"]
    if dom["contains_sublevel"]:
        return
    rd = view["domain"]
    if rd is None:
        raise Refused("the verifier proved only {x in D : V <= c} for a box D that does not contain all of "
                      "{V <= c}; the region claims the whole sublevel set")
    if not (np.all(np.asarray(rd["lo"]) >= np.asarray(dom["lo"])) and np.all(np.asarray(rd["hi"])
                                                                            <= np.asarray(dom["hi"]))):
        raise Refused("the region's box is not inside the box the verifier proved the level on")


def verifier(record, region, fingerprint) -> None:
    claim = record.claim
    if claim["strategy"] != PRODUCTION:
        raise Refused(f"the verdict is of the cell test {claim['strategy']!r}, not the sound {PRODUCTION!r} one")
    ex, kids = claim["exclusion"], record.children
    if ex is None:
        if kids:
            raise Refused("a verifier record without an exclusion set has no children")
    else:
        if len(kids) != 1 or kids[0].subject != ex["subject"]:
            raise Refused("the verifier record lacks the record of its exclusion set")
        coords = claim.get("coordinates")
        ex_region = region_from_state(ex["state"]) if ex.get("state") is not None else None
        check_record(kids[0], ex_region, coords["system"] if coords is not None else fingerprint)
    if region is not None:
        _matches(region, claim, record.kind)


def sep_taylor(record, region, fingerprint) -> None:
    if record.children:
        raise Refused("a sep_taylor record has no children")
    if region is not None and (region.type_name != "quadratic_sublevel" or region.c != record.claim["level"]):
        raise Refused("a sep_taylor record proves the quadratic set {x^T P x <= level}")


def union(record, region, fingerprint) -> None:
    members = getattr(region, "members", None) if region is not None else None
    if region is not None and (members is None or len(members) != len(record.children)):
        raise Refused("a union record needs one child record per member")
    for k, child in enumerate(record.children):
        try:
            check_record(child, None if members is None else members[k], fingerprint)
        except Refused as exc:
            raise Refused(f"union member {k}: {exc}") from None


def linear_image(record, region, fingerprint) -> None:
    src, kids = record.claim["source"], record.children
    if len(kids) != 1 or kids[0].subject != src["subject"]:
        raise Refused("a linear_image record needs the record of its source set")
    check_record(kids[0], region_from_state(src["state"]), record.claim["source_system"])
    if region is not None and region.type_name not in ("quadratic_sublevel", "ball"):
        raise Refused("a linear_image record proves an ellipsoid")


def flow(record, region, fingerprint) -> None:
    claim, kids = record.claim, record.children
    if len(kids) != 1 or kids[0].subject != claim["core"]["subject"]:
        raise Refused("a flow record needs the record of its core K (one child, about the core)")
    if claim["degree"] not in (1, 2) or not 1 <= claim["order"] <= 8 or claim["degree"] > claim["order"]:
        raise Refused(f"a flow record states order 1..8 and degree 1 or 2 <= order, got {claim['order']!r}, "
                      f"{claim['degree']!r}")
    core = None
    if region is not None:
        core = getattr(region, "core", None)
        if region.type_name != "flow_certified" or core is None:
            raise Refused(f"a flow record proves a flow_certified region; {region.name!r} is a {region.type_name}")
    check_record(kids[0], core, fingerprint)
    if region is None:
        return
    b = region.boxes
    if b["lo"].shape[0] != claim["n_boxes"]:
        raise Refused(f"the record proves {claim['n_boxes']} boxes, the region has {b['lo'].shape[0]}")
    target, chain = np.asarray(b["target"]), claim["chain_target"]
    if target.size and (target.min() < 0 or target.max() >= len(claim["targets"])):
        raise Refused("a box names a target the record does not list")
    if chain is not None and np.any(np.asarray(b["depth"])[target == chain] < 1):
        raise Refused("a box of the first round cannot have entered boxes of an earlier round")
    if not (np.all(np.isfinite(b["lo"])) and np.all(np.isfinite(b["hi"])) and np.all(b["lo"] <= b["hi"])):
        raise Refused("box corners must be finite with lo <= hi")


_VERIFIER_KEYS = {"candidate", "level", "domain", "exclusion", "strategy", "coordinates"}
register_kind("verifier", _VERIFIER_KEYS, verifier)
register_kind("expression", _VERIFIER_KEYS | {"formula"}, verifier)
register_kind("sep_taylor", {"level", "radius", "equilibrium_box", "B2"}, sep_taylor)
register_kind("union", (), union)
register_kind("linear_image", {"T", "T_inv", "source", "source_system"}, linear_image)
register_kind("flow", {"step", "order", "degree", "settings", "core", "targets", "chain_target", "n_boxes"},
              flow)
