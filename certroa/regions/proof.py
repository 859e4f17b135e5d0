"""The proof record a verified region carries: what was proven, for which system, about which set (issue #14).

A region is *verified* because a certroa prover made a `ProofRecord` for it, not because of its `kind` label.

    ProofRecord(kind, system, subject, claim, details, children)      schema "certroa.proof/1"

* `kind`: which prover: "verifier" (the adaptive-cell verifier of `grad V . f < 0`), "expression" (the same for a
  user's V), "sep_taylor" (the SEP neighbourhood's Taylor proof), "union", "linear_image" (a proven set mapped to
  other linear coordinates), "flow"; more kinds join through `register_kind`, with the claim keys they must
  state and a validator of their own (`certroa.regions.trust`).
* `system`: `System.fingerprint` (sha256 hex of the tape's instructions, constants as `float.hex`, and of the
  model parameters) - a record is only about that system.
* `subject`: `subject_digest(region)`, the digest of the arrays and parameters that define the set (P and c,
  network weights and level, boxes...; never its name, labels, evidence or record) - a record cannot move to
  another set.
* `claim`: what is proven, in words (`statement`) and parameters (candidate, level, domain box, exclusion,
  verifier strategy "production", coordinates...); `details`: verdict statistics (cells, depth, verifier
  settings; no timings, which change between runs); both JSON-able, floats finite (written exactly: `repr`
  round-trips and `digest` uses float.hex).
* `children`: the records this proof relies on (the exclusion set's, a flow target's, the members of a union).

Records are frozen (claim and details become read-only mappings and tuples), compare by value, and
`to_dict` / `from_dict` round-trip through JSON; `from_dict` validates strictly (exact keys, schema string,
known kind, 64-hex digests, required claim keys, finite floats) and raises RegionFileError naming the problem.

Whether a region may be trusted is decided in one place, `certroa.regions.trust` (re-exported here):
`check(region, system)` (the record is well-formed, about this very set, made for this system, and every kind's
validator accepts it and its children) and `require_verified(region, system)` (the same, plus the label, or a
VerificationError saying why not).  Neither re-runs the proof (a record can be written by hand: there is no
signature); `certroa recheck` does (`certroa.certificates.recheck`).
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

__all__ = ["SCHEMA", "PRODUCTION", "ProofRecord", "ProofCheck", "check", "check_record", "require_verified",
           "record_of", "subject_digest", "register_kind", "claim_keys", "validator_of", "digest", "array_digest",
           "float_digest", "canonical"]

SCHEMA = "certroa.proof/1"
#: the verifier's sound cell test (`certificates.cell_test.PRODUCTION`); only its verdicts prove anything
PRODUCTION = "production"
_HEX = re.compile(r"[0-9a-f]{64}")
_KEYS = ("schema", "kind", "system", "subject", "claim", "details", "children")
#: claim keys each kind must state (besides "statement", required for all)
_CLAIM_KEYS: dict[str, frozenset] = {}
#: kind -> validator(record, region | None, system fingerprint) (`certroa.regions.trust`); None: the default
_VALIDATORS: dict[str, Any] = {}


def register_kind(kind: str, claim_keys=(), validator=None) -> None:
    """Admit a new proof kind, with the claim keys its records must carry (besides "statement") and its validator.

    `validator(record, region, fingerprint)` is called by `check` for every record of this kind in a tree, with the
    region it is about when known (else None) and the system fingerprint it must be for; it raises
    `certroa.regions.trust.Refused(reason)` to refuse, and checks the record's children itself
    (`certroa.regions.trust.check_record(child, child_region, child_fingerprint)`).  None: every child is checked
    as a record of the same system, about a set not known here (`trust.same_system_children`)."""
    if not isinstance(kind, str) or not kind.isidentifier():
        raise ConfigError(f"proof kind must be an identifier, got {kind!r}")
    if validator is not None and not callable(validator):
        raise ConfigError(f"the validator of proof kind {kind!r} must be callable")
    _CLAIM_KEYS[kind] = frozenset(claim_keys)
    _VALIDATORS[kind] = validator


def claim_keys(kind: str) -> frozenset:
    return _CLAIM_KEYS[kind] | {"statement"}


def validator_of(kind: str):
    """The validator registered for `kind` (None: the default)."""
    return _VALIDATORS.get(kind)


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

    def __reduce__(self):
        # pickled as its dict (read-only mappings do not pickle): regions travel to oracle worker processes
        return (ProofRecord.from_dict, (self.to_dict(),))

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
_META_LABELS = ("name", "kind", "status", "evidence", "proof", "origin")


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
    name, kind, status, evidence or record (nor those of nested regions).  One ulp in P, c or a network weight
    changes it."""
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


# the trust decisions and the built-in kinds (each registers itself); imported last: they use the names above
from certroa.regions import proof_kinds  # noqa: E402, F401
from certroa.regions.trust import ProofCheck, check, check_record, record_of, require_verified  # noqa: E402
