"""`FlowCertified`: the verified core K united with the boxes proven by validated integration into K.

One membership rule everywhere, on a slice plane or off it: `x` is in the region iff `x` is in K or in some
proven box (`BoxIndex`).  Slice boxes have an off-plane half-width > 0, so every proven box has volume in R^n.
Per-box evidence is kept as arrays (saved in the `.npz`): `lo`, `hi` `(P, n)`, `t_entry` (s), `width` (largest
edge of the final enclosure's hull), `target` (index into `evidence["targets"]`), `family` (0 slice, 1 point,
2 window box), `depth` (= the round it was proven in: a box that entered earlier proven boxes, `target` = the
chain index, entered boxes of smaller depth only).

Kind `verified` only with the `flow` proof record `certify_flow` makes (`record.py`; its child is K's record);
a set built by hand, or loaded without a record, is of kind `reference` like every other region.
"""

from __future__ import annotations

import numpy as np

from certroa.certificates.flow.box_index import BoxIndex
from certroa.regions.base import Region, register

BOX_FIELDS = ("lo", "hi", "t_entry", "width", "target", "family", "depth")


@register
class FlowCertified(Region):
    """`K ∪ (proven boxes)`; kind `verified` only with the record `certify_flow` makes (module docstring).

    Args:
        core: the verified region K the boxes flow into.
        boxes: dict with the arrays of `BOX_FIELDS`.
    """

    type_name = "flow_certified"

    def __init__(self, core: Region, boxes: dict, name: str = "flow", kind: str = "reference",
                 status: str = "inconclusive", evidence: dict | None = None, proof=None):
        super().__init__(core.n, name, kind, status, evidence, proof)
        self.core = core
        n = core.n
        self.boxes = {k: np.asarray(boxes[k]) for k in BOX_FIELDS}
        self.boxes["lo"] = self.boxes["lo"].reshape(-1, n).astype(float)
        self.boxes["hi"] = self.boxes["hi"].reshape(-1, n).astype(float)
        self.index = BoxIndex(self.boxes["lo"], self.boxes["hi"])

    @property
    def n_boxes(self) -> int:
        return int(self.boxes["lo"].shape[0])

    def _contains(self, X):
        return self.core.contains(X) | self.index.contains_points(X)

    def bounding_box(self):
        parts_lo, parts_hi = [self.boxes["lo"]], [self.boxes["hi"]]
        bb = self.core.bounding_box() if hasattr(self.core, "bounding_box") else None
        if bb is None:
            return None
        parts_lo.append(np.asarray(bb[0])[None])
        parts_hi.append(np.asarray(bb[1])[None])
        return np.vstack(parts_lo).min(0), np.vstack(parts_hi).max(0)

    def flow_targets(self, system) -> list:
        """Entry tests of this region as a target K (chaining across runs): K's own, then the boxes."""
        from certroa.certificates.flow.targets import BoxTarget, targets_of

        out = targets_of(self.core, system)
        if self.n_boxes:
            out.append(BoxTarget(self.boxes["lo"], self.boxes["hi"], name=f"{self.name}_boxes"))
        return out

    def _arrays(self):
        meta, arrays = self.core.state()
        out = {f"core__{k}": v for k, v in arrays.items()}
        out.update({f"box_{k}": v for k, v in self.boxes.items()})
        return {"core": meta}, out

    @classmethod
    def _from_arrays(cls, params, arrays, common):
        core = Region.from_state(params["core"], {k[6:]: v for k, v in arrays.items() if k.startswith("core__")})
        boxes = {k: arrays[f"box_{k}"] for k in BOX_FIELDS}
        return cls(core, boxes, common["name"], common["kind"], common["status"], common["evidence"])
