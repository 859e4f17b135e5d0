"""The Region contract every estimate ends as (ARCHITECTURE.md), and its file format.

A Region answers `contains(X)` for an `(m, n)` array of SEP-shifted states with an `(m,)` bool
array, and carries `name`, `kind` (`verified` | `probabilistic` | `reference`), a `status` from
`STATUSES`, an `evidence` dict (levels, timings, bounds used...) and, when a certroa prover made it, its proof
record `proof` (`certroa.regions.proof`); `bounding_box()` and `sublevel_set()` are optional.  Kind `verified`
needs a record (the default kind of every set is `reference`); whether a region is *trusted* is decided by
`certroa.regions.trust.require_verified(region, system)`, never by the label alone.

Regions are saved as one `.npz` file: the arrays of the region plus a JSON `__meta__` entry naming the registered
type, with the record and the system the region was made for (`origin`: fingerprint, case file path, its
sha256 and text; `System.identity()`).  `load_region` is strict: anything that is not such a file is "not a
certroa region file", and a record must be well-formed and about the arrays read (subject digest), a region of
kind `verified` must carry one.

A type registers itself with `@register` where it is defined; `certroa/__init__.py` imports every module that
defines one, so `certroa.load_region` reads them all (this layer imports nothing above it).
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from certroa.errors import ConfigError, RegionFileError
from certroa.regions.proof import ProofRecord, check

KINDS = ("verified", "probabilistic", "reference")
#: closed set of statuses: verified (proven), refuted (a counterexample exists), inconclusive (neither),
#: estimated (a probabilistic readout, never a proof).
STATUSES = ("verified", "refuted", "inconclusive", "estimated")

_REGISTRY: dict[str, type["Region"]] = {}


def register(cls: type["Region"]) -> type["Region"]:
    """Class decorator: make a Region type loadable by `load_region` under `cls.type_name`."""
    _REGISTRY[cls.type_name] = cls
    return cls


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    return obj


class Region(ABC):
    """A set of states in R^n with provenance.

    Subclasses set `type_name`, implement `_contains`, `_arrays` and `_from_arrays`.
    """

    type_name: ClassVar[str] = "region"

    def __init__(self, n: int, name: str, kind: str, status: str, evidence: dict | None = None,
                 proof: ProofRecord | None = None):
        if kind not in KINDS:
            raise ConfigError(f"region kind must be one of {KINDS}, got {kind!r}")
        if status not in STATUSES:
            raise ConfigError(f"region status must be one of {STATUSES}, got {status!r}")
        if kind == "verified" and status != "verified":
            # Only a verifier's positive verdict may produce a region of kind 'verified'.
            raise ConfigError("a region of kind 'verified' must have status 'verified'")
        if proof is not None and not isinstance(proof, ProofRecord):
            raise ConfigError(f"proof must be a ProofRecord, got {type(proof).__name__}")
        if kind == "verified" and proof is None:
            raise ConfigError("a region of kind 'verified' needs the proof record of a certroa prover "
                              "(sep_neighbourhood, certify_quadratic, certify_neural, certroa.verify); a set made by "
                              "hand is of kind 'reference'")
        self.n, self.name, self.kind, self.status = int(n), name, kind, status
        self.evidence = dict(evidence or {})
        self.proof = proof
        #: the system the region was made for (`System.identity()`), when known (set by `save(system=)` / load)
        self.origin: dict | None = None

    def contains(self, X) -> np.ndarray:
        """`(m,)` bool: which rows of the `(m, n)` array `X` lie in the region."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim == 1:
            X = X[None, :]
        if X.ndim != 2 or X.shape[1] != self.n:
            raise ConfigError(f"region {self.name!r} lives in R^{self.n}; got states of shape {X.shape}")
        return np.asarray(self._contains(X), dtype=bool)

    @abstractmethod
    def _contains(self, X: np.ndarray) -> np.ndarray: ...

    def bounding_box(self) -> tuple[np.ndarray, np.ndarray] | None:
        """`(lo, hi)` `(n,)` each, an axis box containing the region (for sampling it), or None if unknown."""
        return None

    def sublevel_set(self) -> dict | None:
        """For a Lyapunov sublevel set `{x in D : V(x) <= c}` (`x = M y` with coordinates): `{"candidate": {type,
        digest}, "level": c, "domain": {lo, hi} | None (no box: all of {V <= c}), "coords": M | None}`, what a
        verifier record must match (`proof_kinds`); None for other sets."""
        return None

    @abstractmethod
    def _arrays(self) -> tuple[dict, dict[str, np.ndarray]]:
        """`(params, arrays)`: JSON-able parameters and numpy arrays that rebuild the region."""

    @classmethod
    @abstractmethod
    def _from_arrays(cls, params: dict, arrays: dict[str, np.ndarray], common: dict) -> "Region": ...

    # -- persistence -------------------------------------------------------------------------
    def state(self) -> tuple[dict, dict[str, np.ndarray]]:
        params, arrays = self._arrays()
        meta = {"type": self.type_name, "n": self.n, "name": self.name, "kind": self.kind,
                "status": self.status, "evidence": _jsonable(self.evidence), "params": _jsonable(params),
                "proof": None if self.proof is None else self.proof.to_dict()}
        return meta, arrays

    def save(self, path: str | Path, system=None) -> Path:
        """Write the region to `path` (`.npz` appended if missing); returns the path written.

        `system`: the System the region was made for; its identity (fingerprint, case file path, sha256 and
        text) is written as `origin`, so `certroa check` / `recheck` find the case (default: `self.origin`)."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        if system is not None:
            self.origin = system.identity()
        meta, arrays = self.state()
        meta["origin"] = self.origin
        np.savez_compressed(path, __meta__=np.array(json.dumps(meta)), **arrays)
        return path

    @staticmethod
    def from_state(meta: dict, arrays: dict[str, np.ndarray]) -> "Region":
        """Rebuild a region from `state()` (and a saved file's `__meta__`); RegionFileError when its record is
        malformed or not about these arrays, or when it is of kind verified without one."""
        if not isinstance(meta, dict):
            raise RegionFileError("the region description must be a JSON object")
        cls = _REGISTRY.get(meta.get("type"))
        if cls is None:
            raise RegionFileError(f"unknown region type {meta.get('type')!r}; known: {sorted(_REGISTRY)} "
                                  "(import certroa, or the module that defines the type, first)")
        missing = [k for k in ("n", "name", "kind", "status", "evidence", "params") if k not in meta]
        if missing:
            raise RegionFileError(f"the region description lacks {missing}")
        proof = ProofRecord.from_dict(meta["proof"]) if meta.get("proof") is not None else None
        kind, status = meta["kind"], meta["status"]
        if kind not in KINDS or status not in STATUSES or (kind == "verified" and status != "verified"):
            raise RegionFileError(f"region kind {kind!r} / status {status!r} is not one of {KINDS} / {STATUSES}")
        if kind == "verified" and proof is None:
            raise RegionFileError(f"region {meta['name']!r} says it is verified but carries no proof record; "
                                  "only regions a certroa prover made are verified")
        # built unlabelled (every type's constructor takes the labels), labelled once its record is checked
        common = {k: meta[k] for k in ("n", "name", "evidence")}
        common.update(kind="reference" if kind == "verified" else kind,
                      status="inconclusive" if kind == "verified" else status)
        try:
            region = cls._from_arrays(meta["params"], arrays, common)
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            if isinstance(exc, RegionFileError):
                raise
            raise RegionFileError(f"a {meta['type']} region cannot be rebuilt from these arrays ({exc})") from None
        region.proof = proof
        if proof is not None:
            res = check(region)
            if not res.ok:
                raise RegionFileError(f"region {meta['name']!r}: {res.reason} (the file was changed after it was "
                                      "written, or the record belongs to another region)")
        region.kind, region.status = kind, status
        return region

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, n={self.n}, kind={self.kind!r}, status={self.status!r})"


def load_region(path: str | Path) -> Region:
    """Read a region written by `Region.save` (any type registered so far; `certroa.load_region`: all of them).

    Raises RegionFileError: the file is missing, is not a certroa region file, or its record is malformed or not
    about its arrays (module docstring).  The system binding is checked where the system is known
    (`certroa check`, `recheck`, every trust site)."""
    path = Path(path)
    if not path.exists() and path.with_name(path.name + ".npz").exists():
        path = path.with_name(path.name + ".npz")
    if not path.is_file():
        raise RegionFileError(f"region file {str(path)!r} does not exist" +
                              (" (it is a directory)" if path.is_dir() else ""))
    hint = "regions are written by `certroa run` (DIR/regions/*.npz), `certroa verify --out` or Region.save"
    try:
        z = np.load(path, allow_pickle=False)
        if not hasattr(z, "files"):  # a bare .npy array
            raise ValueError("a bare array, no region description")
        with z:
            if "__meta__" not in z.files:
                raise ValueError("no region description")
            meta = json.loads(str(z["__meta__"]))
            arrays = {k: z[k] for k in z.files if k != "__meta__"}
    except (OSError, KeyError, ValueError, EOFError, UnicodeDecodeError) as exc:
        why = "it holds Python objects" if "Object arrays" in str(exc) else "not an .npz archive with a region"
        raise RegionFileError(f"{path} is not a certroa region file ({why}); {hint}") from None
    if not isinstance(meta, dict):
        raise RegionFileError(f"{path} is not a certroa region file (bad region description); {hint}")
    try:
        region = Region.from_state(meta, arrays)
    except RegionFileError as exc:
        raise RegionFileError(f"{path}: {exc}") from None
    origin = meta.get("origin")
    region.origin = origin if isinstance(origin, dict) else None
    return region
