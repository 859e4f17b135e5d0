"""Exact, platform-independent digests of numbers, arrays and JSON-like records (sha256, hex).

A digest must change when any number that defines a proof changes by one ulp, and must not change between two
runs, machines or library versions that produce the same numbers.  So nothing is hashed through a printed form:

* a float is written as `float.hex` (exact; `-0.0` and `0.0` differ, as they do as bits);
* an array as its dtype (little-endian), its shape and its raw bytes;
* a JSON-like value through `canonical`: dict keys sorted, every leaf tagged with its type (`"f:"` float hex,
  `"s:"` string, ints and bools as JSON), arrays replaced by their digest.

Why by hand: hashlib and json are the libraries; what is added is only the canonical form.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

import numpy as np


def array_digest(a) -> str:
    """sha256 of an array's little-endian dtype, shape and bytes (C order)."""
    a = np.asarray(a)
    if a.dtype.byteorder == ">" or (a.dtype.byteorder == "=" and np.little_endian is False):
        a = a.astype(a.dtype.newbyteorder("<"))
    a = np.ascontiguousarray(a)
    h = hashlib.sha256(f"{a.dtype.newbyteorder('<').str}|{a.shape}|".encode())
    h.update(a.tobytes(order="C"))
    return h.hexdigest()


def float_digest(x: float) -> str:
    """sha256 of `float.hex(x)`."""
    return hashlib.sha256(float(x).hex().encode()).hexdigest()


def canonical(obj: Any) -> Any:
    """The canonical JSON-able form of `obj` (module docstring); raises TypeError for anything else."""
    if obj is None or isinstance(obj, (bool, np.bool_)):
        return None if obj is None else bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return "f:" + float(obj).hex()
    if isinstance(obj, str):
        return "s:" + obj
    if isinstance(obj, np.ndarray):
        return {"array": array_digest(obj)}
    if isinstance(obj, (list, tuple)):
        return [canonical(v) for v in obj]
    if isinstance(obj, dict) or hasattr(obj, "keys"):
        out = {}
        for k in obj.keys():
            if not isinstance(k, str):
                raise TypeError(f"digest: dictionary keys must be strings, got {k!r}")
            out[k] = canonical(obj[k])
        return out
    raise TypeError(f"digest: cannot hash a {type(obj).__name__} exactly; give numbers, strings, lists, dicts "
                    "or numpy arrays")


def digest(obj: Any) -> str:
    """sha256 hex digest of `canonical(obj)` written as compact JSON with sorted keys."""
    text = json.dumps(canonical(obj), sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()
