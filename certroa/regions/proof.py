"""The proof record a verified region carries: what was proven, for which system, about which set (issue #14).

A region is *verified* because a certroa prover made a `ProofRecord` for it, not because of its `kind` label.

    ProofRecord(kind, system, subject, claim, details, children)      schema "certroa.proof/1"

* `kind`: which prover: "verifier" (the adaptive-cell verifier of `grad V . f < 0`), "sep_taylor" (the SEP
  neighbourhood's Taylor proof), "union", "flow", "expression" (a user V through the verifier); more kinds
  join through `register_kind` (with the claim keys they must state).
* `system`: `System.fingerprint` (sha256 hex of the tape's instructions, constants as `float.hex`, and of the
  model parameters) - a record is only about that system.
* `subject`: `subject_digest(region)`, the digest of the arrays and parameters that define the set (P and c,
  network weights and level, boxes...; never its name, labels or evidence) - a record cannot move to another set.
* `claim`: what is proven, in words (`statement`) and parameters (level, domain box, exclusion digest,
  verifier strategy "production", ...); `details`: verdict statistics (cells, depth; no timings, which change
  between runs); both JSON-able, floats finite (written exactly: `repr` round-trips and `digest` uses float.hex).
* `children`: the records this proof relies on (the exclusion set's, a flow target's, the members of a union).

Records are frozen (claim and details become read-only mappings and tuples), compare by value, and
`to_dict` / `from_dict` round-trip through JSON; `from_dict` validates strictly (exact keys, schema string,
known kind, 64-hex digests, required claim keys, finite floats) and raises RegionFileError naming the problem.

`check(region, system=None)` is cheap and proves nothing by itself: it says that `region` carries a well-formed
record (attribute `proof`, or `evidence["proof"]` as a dict) whose subject is this very set and - when `system` is
given - whose whole tree was made for this system; a union's children must be its members' records, in order.
It does not re-run the proof (a record can be written by hand: there is no signature); re-running is `recheck`
(planned).  Without `system` the system binding is not checked (`ProofCheck.system_checked` is False).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from certroa.digest import array_digest, canonical, digest, float_digest
from certroa.errors import ConfigError, RegionFileError

__all__ = ["SCHEMA", "ProofRecord", "ProofCheck", "check", "subject_digest", "register_kind", "claim_keys",
           "digest", "array_digest", "float_digest", "canonical"]

SCHEMA = "certroa.proof/1"
_HEX = re.compile(r"[0-9a-f]{64}")
_KEYS = ("schema", "kind", "system", "subject", "claim", "details", "children")
#: claim keys each kind must state (besides "statement", required for all)
_CLAIM_KEYS: dict[str, frozenset] = {
    "verifier": frozenset({"level", "domain", "exclusion", "strategy"}),
    "sep_taylor": frozenset({"level", "radius", "equilibrium_box"}),
    "union": frozenset(),
    "flow": frozenset(),
    "expression": frozenset({"formula"}),
}


def register_kind(kind: str, claim_keys=()) -> None:
    """Admit a new proof kind, with the claim keys its records must carry (besides "statement")."""
    if not isinstance(kind, str) or not kind.isidentifier():
        raise ConfigError(f"proof kind must be an identifier, got {kind!r}")
    _CLAIM_KEYS[kind] = frozenset(claim_keys)


def claim_keys(kind: str) -> frozenset:
    return _CLAIM_KEYS[kind] | {"statement"}


def _freeze(v: Any, where: str, error=ConfigError) -> Any:
    """Deep read-only copy of a JSON-like value (dicts -> mappingproxy, lists -> tuples); rejects the rest."""
    if v is None or isinstance(v, (bool, str)):
        return v
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(float(v)):
            raise error(f"proof record {where}: non-finite number {v!r} (write None, or leave it out)")
        return float(v)
    if isinstance(v, (list, tuple)):
        return tuple(_freeze(x, f"{where}[{k}]", error) for k, x in enumerate(v))
    if isinstance(v, np.ndarray):
        return _freeze(v.tolist(), where, error)
    if isinstance(v, Mapping):
        out = {}
        for k, x in v.items():
            if not isinstance(k, str):
                raise error(f"proof record {where}: keys must be strings, got {k!r}")
            out[k] = _freeze(x, f"{where}.{k}", error)
        return MappingProxyType(out)
    raise error(f"proof record {where}: {type(v).__name__} is not JSON-able (numbers, strings, lists, dicts)")


def _thaw(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {k: _thaw(x) for k, x in v.items()}
    if isinstance(v, tuple):
        return [_thaw(x) for x in v]
    return v


@dataclass(frozen=True, eq=True)
class ProofRecord:
    """One proof (module docstring).  `claim` and `details` are frozen on construction."""

    kind: str
    system: str
    subject: str
    claim: Mapping = field(default_factory=dict)
    details: Mapping = field(default_factory=dict)
    children: tuple = ()
    schema: str = SCHEMA

    def __post_init__(self):
        self._validate(ConfigError)
        object.__setattr__(self, "claim", _freeze(self.claim, "claim"))  # frozen dataclass: set once, here
        object.__setattr__(self, "details", _freeze(self.details, "details"))
        object.__setattr__(self, "children", tuple(self.children))

    def _validate(self, error) -> None:
        if self.schema != SCHEMA:
            raise error(f"proof record: schema {self.schema!r} is not supported; this certroa reads {SCHEMA!r}")
        if self.kind not in _CLAIM_KEYS:
            raise error(f"proof record: unknown kind {self.kind!r}; known: {sorted(_CLAIM_KEYS)}")
        for name in ("system", "subject"):
            v = getattr(self, name)
            if not (isinstance(v, str) and _HEX.fullmatch(v)):
                raise error(f"proof record: {name} must be a 64-digit lowercase sha256 hex digest, got {v!r}")
        if not isinstance(self.claim, Mapping) or not isinstance(self.details, Mapping):
            raise error("proof record: claim and details must be dictionaries")
        missing = claim_keys(self.kind) - set(self.claim)
        if missing:
            raise error(f"proof record ({self.kind}): claim lacks {sorted(missing)}")
        if not isinstance(self.claim["statement"], str) or not self.claim["statement"]:
            raise error("proof record: claim['statement'] must be a non-empty string saying what is proven")
        if not all(isinstance(c, ProofRecord) for c in self.children):
            raise error("proof record: children must be ProofRecords")

    def __hash__(self) -> int:
        return hash(self.digest())

    def to_dict(self) -> dict:
        """Plain JSON-able dict (floats as floats: JSON's repr round-trips them exactly)."""
        return {"schema": self.schema, "kind": self.kind, "system": self.system, "subject": self.subject,
                "claim": _thaw(self.claim), "details": _thaw(self.details),
                "children": [c.to_dict() for c in self.children]}

    @classmethod
    def from_dict(cls, d: Any) -> "ProofRecord":
        """Strict inverse of `to_dict`; RegionFileError on any deviation."""
        if not isinstance(d, Mapping):
            raise RegionFileError(f"proof record must be a dictionary, got {type(d).__name__}")
        keys = set(d)
        if keys != set(_KEYS):
            extra, missing = sorted(keys - set(_KEYS)), sorted(set(_KEYS) - keys)
            raise RegionFileError(f"proof record: unexpected keys {extra} / missing keys {missing}")
        if not isinstance(d["children"], (list, tuple)):
            raise RegionFileError("proof record: children must be a list")
        children = tuple(cls.from_dict(c) for c in d["children"])
        claim = _freeze(d["claim"], "claim", RegionFileError) if isinstance(d["claim"], Mapping) else d["claim"]
        details = _freeze(d["details"], "details", RegionFileError) if isinstance(d["details"], Mapping) \
            else d["details"]
        raw = object.__new__(cls)  # validate with the file's error type before the constructor's checks
        for k, v in (("schema", d["schema"]), ("kind", d["kind"]), ("system", d["system"]),
                     ("subject", d["subject"]), ("claim", claim), ("details", details), ("children", children)):
            object.__setattr__(raw, k, v)
        raw._validate(RegionFileError)
        return cls(d["kind"], d["system"], d["subject"], claim, details, children, d["schema"])

    def digest(self) -> str:
        """sha256 hex of the whole record tree (floats exact)."""
        return digest(self.to_dict())

    def walk(self):
        """This record and all its descendants, depth first."""
        yield self
        for c in self.children:
            yield from c.walk()


# -- binding a record to a set ----------------------------------------------------------------------------------
_META_LABELS = ("name", "kind", "status", "evidence")


def _geometry(params: Any) -> Any:
    """Region parameters without the labels and evidence of nested region states (a union's members, a
    readout's core): only what defines the set."""
    if isinstance(params, Mapping):
        nested = {"type", "n", "params"} <= set(params) and "evidence" in params
        return {k: _geometry(v) for k, v in params.items() if not (nested and k in _META_LABELS)}
    if isinstance(params, (list, tuple)):
        return [_geometry(v) for v in params]
    return params


def subject_digest(region) -> str:
    """Digest of what defines the set: its type, dimension, parameters and arrays (`Region._arrays`), without its
    name, kind, status or evidence.  One ulp in P, c or a network weight changes it."""
    params, arrays = region._arrays()
    return digest({"type": region.type_name, "n": int(region.n), "params": _geometry(canonical_params(params)),
                   "arrays": {k: array_digest(v) for k, v in arrays.items()}})


def canonical_params(params: Any) -> Any:
    """numpy scalars and arrays in region parameters as plain values (so the digest sees numbers, not types)."""
    if isinstance(params, Mapping):
        return {k: canonical_params(v) for k, v in params.items()}
    if isinstance(params, (list, tuple)):
        return [canonical_params(v) for v in params]
    if isinstance(params, np.ndarray):
        return params  # digested as an array
    if isinstance(params, (np.floating, np.integer, np.bool_)):
        return params.item()
    return params


@dataclass(frozen=True)
class ProofCheck:
    """Outcome of `check`: `ok`, `reason` (what failed, or what was checked), `system_checked`."""

    ok: bool
    reason: str
    system_checked: bool

    def __bool__(self) -> bool:
        return self.ok


def record_of(region) -> ProofRecord | None:
    """The region's record: attribute `proof` (a ProofRecord) or `evidence["proof"]` (its dict form)."""
    rec = getattr(region, "proof", None)
    if rec is None:
        rec = getattr(region, "evidence", {}).get("proof")
    if rec is None or isinstance(rec, ProofRecord):
        return rec
    return ProofRecord.from_dict(rec)


def check(region, system=None) -> ProofCheck:
    """Does `region` carry a well-formed proof record of itself (for `system`)?  Module docstring."""
    checked = system is not None
    try:
        rec = record_of(region)
    except RegionFileError as exc:
        return ProofCheck(False, f"malformed proof record: {exc}", checked)
    if rec is None:
        return ProofCheck(False, f"region {getattr(region, 'name', '?')!r} carries no proof record", checked)
    subject = subject_digest(region)
    if rec.subject != subject:
        return ProofCheck(False, "the proof record is about another set (subject digest differs)", checked)
    if checked:
        fp = system.fingerprint
        for r in rec.walk():
            if r.system != fp:
                return ProofCheck(False, f"the proof record ({r.kind}) was made for another system "
                                         f"(fingerprint {r.system[:12]}..., this system {fp[:12]}...)", checked)
    if rec.kind == "union":
        members = getattr(region, "members", None)
        if members is None or len(members) != len(rec.children):
            return ProofCheck(False, "a union record needs one child record per member", checked)
        for k, (m, child) in enumerate(zip(members, rec.children, strict=True)):
            if child.subject != subject_digest(m):
                return ProofCheck(False, f"union member {k}: the child record is about another set", checked)
    return ProofCheck(True, f"{rec.kind} record of this set" + (" for this system" if checked else ""), checked)
