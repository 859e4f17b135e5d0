"""The Region contract every estimate ends as (ARCHITECTURE.md), and its file format.

A Region answers `contains(X)` for an `(m, n)` array of SEP-shifted states with an `(m,)` bool
array, and carries `name`, `kind` (`verified` | `probabilistic` | `reference`), a `status` from
`STATUSES` and an `evidence` dict (levels, timings, bounds used...).  Regions are saved as one `.npz`
file: the arrays of the region plus a JSON `__meta__` entry naming the registered type.
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from certroa.errors import ConfigError, RegionFileError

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

    def __init__(self, n: int, name: str, kind: str, status: str, evidence: dict | None = None):
        if kind not in KINDS:
            raise ConfigError(f"region kind must be one of {KINDS}, got {kind!r}")
        if status not in STATUSES:
            raise ConfigError(f"region status must be one of {STATUSES}, got {status!r}")
        if kind == "verified" and status != "verified":
            # Only a verifier's positive verdict may produce a region of kind 'verified'.
            raise ConfigError("a region of kind 'verified' must have status 'verified'")
        self.n, self.name, self.kind, self.status = int(n), name, kind, status
        self.evidence = dict(evidence or {})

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
                "status": self.status, "evidence": _jsonable(self.evidence), "params": _jsonable(params)}
        return meta, arrays

    def save(self, path: str | Path) -> Path:
        """Write the region to `path` (`.npz` appended if missing); returns the path written."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        meta, arrays = self.state()
        np.savez_compressed(path, __meta__=np.array(json.dumps(meta)), **arrays)
        return path

    @staticmethod
    def from_state(meta: dict, arrays: dict[str, np.ndarray]) -> "Region":
        cls = _REGISTRY.get(meta.get("type"))
        if cls is None:
            _import_providers()
            cls = _REGISTRY.get(meta.get("type"))
        if cls is None:
            raise RegionFileError(f"unknown region type {meta.get('type')!r}; known: {sorted(_REGISTRY)} "
                                  "(import the module that defines it first)")
        common = {k: meta[k] for k in ("n", "name", "kind", "status", "evidence")}
        return cls._from_arrays(meta["params"], arrays, common)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, n={self.n}, kind={self.kind!r}, status={self.status!r})"


#: modules of the higher layers that register Region types (certificates, readouts); imported lazily,
#: only when a file names a type not yet registered, so layer 0 never imports them eagerly
_PROVIDERS = ("certroa.certificates", "certroa.certificates.neural", "certroa.certificates.neural.region",
              "certroa.certificates.expression.region", "certroa.active")


def _import_providers() -> None:
    import importlib

    for mod in _PROVIDERS:
        try:
            importlib.import_module(mod)
        except ImportError:
            pass


def load_region(path: str | Path) -> Region:
    """Read a region written by `Region.save`."""
    import certroa.regions  # noqa: F401  (registers the built-in types)

    path = Path(path)
    if not path.exists() and path.with_name(path.name + ".npz").exists():
        path = path.with_name(path.name + ".npz")
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["__meta__"]))
            arrays = {k: z[k] for k in z.files if k != "__meta__"}
    except (OSError, KeyError, ValueError) as exc:
        raise RegionFileError(f"cannot read region file {str(path)!r}: {exc}") from None
    return Region.from_state(meta, arrays)
