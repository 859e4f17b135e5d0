"""Elementary regions: l2 ball, axis box, quadratic sublevel set, and unions of regions.

Every one is of kind `reference` unless built with the proof record of a certroa prover (`proof=`): a set made by
hand proves nothing (`certroa.regions.trust`).
"""

from __future__ import annotations

import numpy as np

from certroa.digest import array_digest
from certroa.regions.base import Region, register
from certroa.regions.proof import ProofRecord, subject_digest
from certroa.regions.trust import require_verified


@register
class Ball(Region):
    """`{x : ||x - center||_2 <= radius}`."""

    type_name = "ball"

    def __init__(self, radius: float, n: int, center=None, name="ball", kind="reference", status="inconclusive",
                 evidence=None, proof=None):
        super().__init__(n, name, kind, status, evidence, proof)
        self.radius = float(radius)
        self.center = np.zeros(n) if center is None else np.asarray(center, float)

    def _contains(self, X):
        return np.sum((X - self.center) ** 2, axis=1) <= self.radius**2

    def bounding_box(self):
        return self.center - self.radius, self.center + self.radius

    def _arrays(self):
        return {"radius": self.radius}, {"center": self.center}

    @classmethod
    def _from_arrays(cls, params, arrays, common):
        return cls(params["radius"], common["n"], arrays["center"], common["name"], common["kind"],
                   common["status"], common["evidence"])


@register
class Box(Region):
    """`{x : lo <= x <= hi}` elementwise."""

    type_name = "box"

    def __init__(self, lo, hi, name="box", kind="reference", status="inconclusive", evidence=None, proof=None):
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        super().__init__(lo.size, name, kind, status, evidence, proof)
        self.lo, self.hi = lo, hi

    def _contains(self, X):
        return np.all((X >= self.lo) & (X <= self.hi), axis=1)

    def bounding_box(self):
        return self.lo.copy(), self.hi.copy()

    def _arrays(self):
        return {}, {"lo": self.lo, "hi": self.hi}

    @classmethod
    def _from_arrays(cls, params, arrays, common):
        return cls(arrays["lo"], arrays["hi"], common["name"], common["kind"], common["status"], common["evidence"])


@register
class QuadraticSublevel(Region):
    """`{x : x^T P x <= c}` for a symmetric positive-definite `P` `(n, n)`; kind `verified` only with the proof
    record of a certroa prover (`certify_quadratic`, `sep_neighbourhood`)."""

    type_name = "quadratic_sublevel"

    def __init__(self, P, c: float, name="quadratic", kind="reference", status="inconclusive", evidence=None,
                 proof=None):
        P = np.asarray(P, float)
        super().__init__(P.shape[0], name, kind, status, evidence, proof)
        self.P, self.c = 0.5 * (P + P.T), float(c)

    def value(self, X: np.ndarray) -> np.ndarray:
        return np.einsum("mi,ij,mj->m", X, self.P, X)

    def sublevel_set(self) -> dict:
        """`V = x^T P x` at level c, no domain box (`Region.sublevel_set`)."""
        return {"candidate": {"type": "quadratic", "digest": array_digest(self.P)}, "level": self.c, "domain": None,
                "coords": None}

    def _contains(self, X):
        return self.value(X) <= self.c

    def bounding_box(self):
        """`|x_i| <= sqrt(c (P^-1)_ii)` (the ellipsoid's extent along each axis, up to round-off)."""
        half = np.sqrt(self.c * np.diag(np.linalg.inv(self.P)))
        return -half, half

    def _arrays(self):
        return {"c": self.c}, {"P": self.P}

    @classmethod
    def _from_arrays(cls, params, arrays, common):
        return cls(arrays["P"], params["c"], common["name"], common["kind"], common["status"], common["evidence"])


@register
class Union(Region):
    """Union of member regions (e.g. a probabilistic readout together with its verified core)."""

    type_name = "union"

    def __init__(self, members: list[Region], name="union", kind="probabilistic", status="estimated", evidence=None,
                 proof=None):
        super().__init__(members[0].n, name, kind, status, evidence, proof)
        self.members = list(members)

    @classmethod
    def of_verified(cls, members: list[Region], system, name: str = "union", evidence=None) -> "Union":
        """A union of kind verified: every member must be a proven set for `system` (`require_verified`); the
        union's record has the members' records as children, in order."""
        for k, m in enumerate(members):
            require_verified(m, system, role=f"union member {k}")
        rec = ProofRecord("union", system.fingerprint, subject_digest(cls(members)),
                          {"statement": "a union of proven subsets of the region of attraction"}, {},
                          tuple(m.proof for m in members))
        return cls(members, name, "verified", "verified", evidence, rec)

    def _contains(self, X):
        out = np.zeros(X.shape[0], dtype=bool)
        for r in self.members:
            out |= r.contains(X)
        return out

    def bounding_box(self):
        """The hull of the members' boxes (None if a member has none)."""
        boxes = [r.bounding_box() for r in self.members]
        if any(b is None for b in boxes):
            return None
        return np.min([b[0] for b in boxes], 0), np.max([b[1] for b in boxes], 0)

    def _arrays(self):
        metas, arrays = [], {}
        for k, r in enumerate(self.members):
            meta, arr = r.state()
            metas.append(meta)
            arrays.update({f"m{k}__{key}": v for key, v in arr.items()})
        return {"members": metas}, arrays

    @classmethod
    def _from_arrays(cls, params, arrays, common):
        members = []
        for k, meta in enumerate(params["members"]):
            prefix = f"m{k}__"
            members.append(Region.from_state(meta, {key[len(prefix):]: v for key, v in arrays.items()
                                                    if key.startswith(prefix)}))
        return cls(members, common["name"], common["kind"], common["status"], common["evidence"])
