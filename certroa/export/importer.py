"""Read an export back: `load_export(path)` -> an `ExportedRegion` of kind `reference`.

A file that left certroa is data, never a proof: whatever its `kind` and `status` say, the region read back is
of kind `reference` (status `inconclusive`), and only `certroa recheck` (which proves it again for a system) can
make a verified region of it.  `contains` is the standalone evaluator's (`evaluator.py`), the same code a user
without certroa runs; `native()` rebuilds the certroa region type (also of kind `reference`) for a recheck.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from certroa.errors import RegionFileError
from certroa.export import evaluator
from certroa.regions import Ball, Box, QuadraticSublevel, Region, Union, register

IMPORTERS: dict = {}


def importer(type_name: str):
    def deco(fn):
        IMPORTERS[type_name] = fn
        return fn
    return deco


_REF = {"kind": "reference", "status": "inconclusive"}


@importer("ball")
def _ball(node):
    return Ball(node["radius"], node["n"], node["center"], name=node.get("name", "ball"), **_REF)


@importer("box")
def _box(node):
    return Box(node["lo"], node["hi"], name=node.get("name", "box"), **_REF)


@importer("quadratic_sublevel")
def _quadratic(node):
    return QuadraticSublevel(node["P"], node["c"], name=node.get("name", "quadratic"), **_REF)


@importer("neural_sublevel")
def _neural(node):
    from certroa.certificates.neural.network import NetworkArrays
    from certroa.certificates.neural.region import NeuralSublevel

    V = node["V"]
    net = NetworkArrays(tuple(np.asarray(W, float) for W in V["weights"]),
                        tuple(np.asarray(b, float) for b in V["biases"]), float(V["eps"]))
    d = node["domain"]
    return NeuralSublevel(net, node["c"], d["lo"], d["hi"], name=node.get("name", "neural"), **_REF)


@importer("expression_sublevel")
def _expression(node):
    import casadi as ca

    from certroa.certificates.expression.region import ExpressionSublevel

    unary = {"neg": lambda a: -a, "twice": lambda a: a + a, "assign": lambda a: a, "sq": lambda a: a * a,
             "sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "exp": ca.exp, "log": ca.log, "sqrt": ca.sqrt,
             "tanh": ca.tanh, "atan": ca.atan, "fabs": ca.fabs, "sign": ca.sign, "inv": lambda a: 1 / a}
    binary = {"add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
              "div": lambda a, b: a / b, "pow": ca.power, "constpow": ca.power}
    x = ca.vertcat(*[ca.SX.sym(f"x{i + 1}") for i in range(node["n"])])
    tape, w, out = node["V"], {}, {}
    for op, inp, outp, c in tape["code"]:
        if op == "input":
            w[outp[0]] = x[inp[1]]
        elif op == "output":
            out[outp[1]] = w[inp[0]]
        elif op == "const":
            w[outp[0]] = ca.SX(c)
        else:
            w[outp[0]] = binary[op](w[inp[0]], w[inp[1]]) if op in binary else unary[op](w[inp[0]])
    d = node["domain"]
    return ExpressionSublevel(out.get(0, ca.SX(0)), x, node["c"], d["lo"], d["hi"], tape.get("formula"),
                              name=node.get("name", "expression"), coords=node.get("coords"), **_REF)


@importer("lcb_readout")
def _readout(node):
    from certroa.active.posterior import GPPosterior
    from certroa.active.readout import LCBReadout

    gp = node["gp"]
    post = GPPosterior.from_data(gp["X"], gp["y"], gp["outputscale"], gp["lengthscale"], gp["alpha"])
    region = LCBReadout(post, native_region(node["core"]), node["pairs"], evaluator.rasters(node["rasters"]),
                        node["half_width"], node["beta"], node["gamma"], node["max_depth"],
                        name=node.get("name", "lcb_readout"))
    region.kind, region.status = _REF["kind"], _REF["status"]  # a file is no estimate certroa made
    return region


@importer("union")
def _union(node):
    return Union([native_region(m) for m in node["members"]], name=node.get("name", "union"), **_REF)


def native_region(node: dict) -> Region:
    """The certroa region type of an export node, of kind `reference` (RegionFileError if there is no importer)."""
    fn = IMPORTERS.get(node["type"])
    if fn is None:
        raise RegionFileError(f"no importer for exported regions of type {node['type']!r} (known: "
                              f"{sorted(IMPORTERS)}); the evaluator still answers contains() for it")
    return fn(node)


@register
class ExportedRegion(Region):
    """A region read from an export document: kind `reference`, `contains` by the standalone evaluator.

    Attributes:
        document: the export document (`certroa.export/1`).
        claimed: `{"kind", "status"}` the file states (what certroa said at export time; not trusted here).
    """

    type_name = "exported"

    def __init__(self, document: dict, name: str | None = None, evidence: dict | None = None):
        doc = evaluator.load(document)
        self.document = doc
        self.claimed = {"kind": doc.get("kind"), "status": doc.get("status")}
        ev = {"source": "certroa export", "claimed": self.claimed, "claim": doc.get("claim"),
              "system": doc.get("system"), "proof": doc.get("proof"), **(evidence or {})}
        super().__init__(doc["n"], name or doc.get("name") or "exported", "reference", "inconclusive", ev)

    def _contains(self, X):
        return evaluator.contains(self.document, X)

    def native(self) -> Region:
        """The certroa region type of the document (kind `reference`), e.g. for `certroa recheck`."""
        return native_region(self.document["region"])

    def _arrays(self):
        return {}, {"document": np.array(json.dumps(self.document))}

    @classmethod
    def _from_arrays(cls, params, arrays, common):
        return cls(json.loads(str(arrays["document"])), common["name"])


def load_export(path) -> ExportedRegion:
    """Read a `certroa export` file (`.json`, or the `.json` beside a `.casadi`; `.py` exports are plain Python)."""
    path = Path(path)
    if path.suffix == ".casadi":
        path = path.with_suffix(".json")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise RegionFileError(f"cannot read export {str(path)!r}: {exc}") from None
    try:
        return ExportedRegion(doc, evidence={"file": str(path)})
    except (ValueError, KeyError) as exc:
        raise RegionFileError(f"{path}: not a certroa export ({exc})") from None
