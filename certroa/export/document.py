"""The export document of a region: the set's numbers and everything its claim depends on (`certroa.export/1`).

    {"schema": "certroa.export/1", "certroa_version", "name", "n", "type", "kind", "status",
     "region": NODE,                        the set (exporters.region_node; evaluator.py reads it)
     "claim": {"statement", "V", "level", "domain", "exclusion", "verified_by", "depends_on"},
     "system": {"name", "fingerprint", "state_names", "state_units"} | null,
     "proof": the proof record (ProofRecord.to_dict()) | null,
     "evidence": the region's evidence (JSON-able; verdict statistics, settings...)}

The claim is what certroa asserted about the set when it was exported, and what that rests on: V and its level,
the domain box D, the exclusion set E (a neighbourhood of the SEP proven by another argument), the system it was
proven for (`System.fingerprint`) and the proof record when the region carries one.  An exported file is data,
not a proof: a region read back (`certroa.load_export`) has kind `reference` until `certroa recheck` proves it.
"""

from __future__ import annotations

import math

import numpy as np

from certroa.export.exporters import region_node
from certroa.version import __version__

SCHEMA = "certroa.export/1"


def jsonable(obj):
    """A JSON-able copy: arrays to lists, numpy scalars to Python, non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    if hasattr(obj, "to_dict"):
        return jsonable(obj.to_dict())
    return str(obj)


def proof_of(region) -> dict | None:
    """The proof record the region carries (`region.proof`, or `evidence["proof"]`) as a dict, or None."""
    rec = getattr(region, "proof", None)
    if rec is None:
        rec = region.evidence.get("proof")
    if rec is None:
        return None
    return jsonable(rec.to_dict() if hasattr(rec, "to_dict") else rec)


_STATEMENTS = {
    "verified": "every state in the set converges to the SEP: grad V . f < 0 was proven (sound cell verifier, "
                "outward-rounded interval bounds) on the set outside the exclusion E, E is proven to lie in the ROA, "
                "and the set is a sublevel set of V inside the domain D",
    "probabilistic": "a probabilistic estimate, never a proof: the lower confidence bound mu - beta sigma of a GP "
                     "surrogate of the oracle's labels is certified >= gamma on the set's cells, joined to a verified "
                     "core",
    "reference": "no claim: the set was not proven (or was only checked by a test strategy)",
}


def _claim(region) -> dict:
    ev = region.evidence
    node = {"quadratic_sublevel": "x^T P x", "neural_sublevel": "neural", "expression_sublevel": "expression"}
    V = node.get(region.type_name)
    domain = None
    if hasattr(region, "lo") and hasattr(region, "hi") and region.type_name != "box":
        domain = {"lo": np.asarray(region.lo).tolist(), "hi": np.asarray(region.hi).tolist()}
    depends = ["V and the level c", "the vector field f (system fingerprint)"] if region.kind == "verified" else []
    if region.kind == "verified":
        depends += ["the domain box D"] if domain else []
        depends += ["the exclusion set E and its own proof"]
    if region.type_name == "lcb_readout":
        depends = ["the GP data and hyperparameters", "beta and gamma", "the verified core", "the oracle's labels"]
    return jsonable({"statement": _STATEMENTS[region.kind] if region.status != "refuted" else
                     "refuted: the verifier found a state in the set where V does not decrease",
                     "V": V, "level": getattr(region, "c", None), "domain": domain,
                     "exclusion": ev.get("exclusion", ev.get("exclude")), "verified_by": ev.get("method"),
                     "strategy": ev.get("strategy", "production" if region.kind == "verified" else None),
                     "depends_on": depends})


def export_document(region, system=None) -> dict:
    """The export document of `region` (module docstring); `system` adds its fingerprint and state names."""
    proof = proof_of(region)
    sysdoc = None
    if system is not None:
        if system.n != region.n:
            from certroa.errors import ConfigError

            raise ConfigError(f"the region lives in R^{region.n}, system {system.name!r} in R^{system.n}")
        sysdoc = {"name": system.name, "fingerprint": system.fingerprint, "state_names": list(system.state_names),
                  "state_units": list(getattr(system, "state_units", [""] * system.n))}
    elif proof is not None and proof.get("system"):
        sysdoc = {"name": None, "fingerprint": proof["system"], "state_names": None, "state_units": None}
    return {"schema": SCHEMA, "certroa_version": __version__, "name": region.name, "n": int(region.n),
            "type": region.type_name, "kind": region.kind, "status": region.status, "region": region_node(region),
            "claim": _claim(region), "system": sysdoc, "proof": proof, "evidence": jsonable(region.evidence)}
