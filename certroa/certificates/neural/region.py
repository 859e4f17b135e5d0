"""`NeuralSublevel`: the region `{x in D : V(x) <= c}` of a neural V, D an axis box.

D is the verifier's domain: it proved `V > c` on the boundary of D (or D contains the whole sublevel set),
so the set is a union of components of `{V <= c}` and, with `Vdot < 0` proven on it, lies in the ROA.
Weights are stored as plain arrays in the `.npz` file; `contains` is pure numpy.  Kind `verified` only with the
proof record `certify_neural` makes (the default kind is `reference`).
"""

from __future__ import annotations

import numpy as np

from certroa.certificates.neural.network import NetworkArrays
from certroa.regions.base import Region, register


@register
class NeuralSublevel(Region):
    """`{x : lo <= x <= hi, V(x) <= c}`, `V(x) = ||phi(x) - phi(0)||^2 + eps ||x||^2`.

    Args:
        net: network weights.
        c: level.
        lo, hi: `(n,)` corners of the domain box D.
    """

    type_name = "neural_sublevel"

    def __init__(self, net: NetworkArrays, c: float, lo, hi, name="neural", kind="reference", status="inconclusive",
                 evidence=None, proof=None):
        super().__init__(net.n, name, kind, status, evidence, proof)
        self.net, self.c = net, float(c)
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)

    def bounding_box(self):
        """`(lo, hi)`: the domain box, which contains the region."""
        return self.lo.copy(), self.hi.copy()

    def sublevel_set(self) -> dict:
        """V (the weights' digest), c and the box D (`Region.sublevel_set`)."""
        return {"candidate": {"type": "neural", "digest": self.net.digest()}, "level": self.c,
                "domain": {"lo": self.lo.tolist(), "hi": self.hi.tolist()}, "coords": None}

    def value(self, X: np.ndarray) -> np.ndarray:
        return self.net.value(np.asarray(X, float))

    def _contains(self, X):
        inside = np.all((X >= self.lo) & (X <= self.hi), axis=1)
        out = np.zeros(X.shape[0], bool)
        if inside.any():
            out[inside] = self.net.value(X[inside]) <= self.c
        return out

    def _arrays(self):
        arrays = {f"net_{k}": v for k, v in self.net.to_dict().items()}
        arrays.update({"lo": self.lo, "hi": self.hi})
        return {"c": self.c}, arrays

    @classmethod
    def _from_arrays(cls, params, arrays, common):
        net = NetworkArrays.from_dict({k[4:]: v for k, v in arrays.items() if k.startswith("net_")})
        return cls(net, params["c"], arrays["lo"], arrays["hi"], common["name"], common["kind"], common["status"],
                   common["evidence"])
