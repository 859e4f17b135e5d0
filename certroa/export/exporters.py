"""One exporter per Region type: the numbers that define the set as a JSON node (`evaluator.py` reads them back).

    EXPORTERS = {type_name: exporter(region) -> node}       node = {"type", "n", ...the set's numbers}

A new region type (e.g. the flow helper's boxes) adds one function with `@exporter("its_type_name")` here, one
membership rule in `evaluator.CONTAINS`, one entry in docs/export.schema.json, and, to be read back as a certroa
region, one importer in `importer.IMPORTERS`.  Floats are JSON numbers (Python writes the shortest text that
reads back to the same float64), except the bit-packed rasters of the readout (base64).
"""

from __future__ import annotations

import base64

import numpy as np

from certroa.errors import ConfigError
from certroa.systems.tape import Tape

EXPORTERS: dict = {}


def exporter(type_name: str):
    """Register `fn(region) -> node` as the exporter of regions of `type_name`."""
    def deco(fn):
        EXPORTERS[type_name] = fn
        return fn
    return deco


def region_node(region) -> dict:
    """The JSON node of `region` (its type's exporter), `{"type", "n", ...}`."""
    fn = EXPORTERS.get(region.type_name)
    if fn is None:
        raise ConfigError(f"regions of type {region.type_name!r} cannot be exported yet (known: {sorted(EXPORTERS)}); "
                          "add an exporter in certroa/export/exporters.py and a rule in certroa/export/evaluator.py")
    return {"type": region.type_name, "n": int(region.n), "name": region.name, **fn(region)}


def _list(a) -> list:
    a = np.asarray(a, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise ConfigError("a region with non-finite numbers cannot be exported")
    return a.tolist()


def _box(lo, hi) -> dict:
    return {"lo": _list(lo), "hi": _list(hi)}


@exporter("ball")
def _ball(r) -> dict:
    return {"center": _list(r.center), "radius": float(r.radius)}


@exporter("box")
def _box_region(r) -> dict:
    return _box(r.lo, r.hi)


@exporter("quadratic_sublevel")
def _quadratic(r) -> dict:
    return {"V": "x^T P x", "P": _list(r.P), "c": float(r.c)}


@exporter("neural_sublevel")
def _neural(r) -> dict:
    net = r.net
    return {"V": {"form": "||phi(x) - phi(0)||^2 + eps ||x||^2, phi = tanh MLP with a linear last layer",
                  "weights": [_list(W) for W in net.Ws], "biases": [_list(b) for b in net.bs], "eps": float(net.eps)},
            "c": float(r.c), "domain": _box(r.lo, r.hi)}


def tape_of(x, expr) -> dict:
    """CasADi's instruction list of a scalar SX `expr(x)`: `{"code": [[op, inputs, outputs, const]], ...}`."""
    tape = Tape(x, expr)
    code = tape.instructions()
    if not all(c is None or np.isfinite(c) for *_, c in code):
        raise ConfigError("V has a non-finite constant; it cannot be exported")
    return {"code": code, "n_work": int(tape.n_work), "n_out": int(tape.n_out)}


@exporter("expression_sublevel")
def _expression(r) -> dict:
    return {"V": {"form": "instruction list (CasADi), in the coordinates y = M^-1 x when coords M is given",
                  "formula": r.formula, **tape_of(r.x, r.expr)},
            "c": float(r.c), "domain": _box(r.lo, r.hi), "coords": None if r.coords is None else _list(r.coords)}


@exporter("union")
def _union(r) -> dict:
    return {"members": [region_node(m) for m in r.members]}


@exporter("lcb_readout")
def _readout(r) -> dict:
    from certroa.active.readout import PLANE_TOL

    post = r.posterior
    packed = np.packbits(np.asarray(r.rasters, bool), axis=-1)
    return {"gp": {"X": _list(post.X), "y": _list(post.y), "outputscale": float(post.outputscale),
                   "lengthscale": float(post.lengthscale), "alpha": float(post.alpha),
                   "kernel": "s2 exp(-||x - x'||^2 / (2 l^2)), noise alpha"},
            "core": region_node(r.core), "pairs": np.asarray(r.pairs, int).tolist(),
            "rasters": {"encoding": "numpy packbits along the last axis, base64", "shape": list(r.rasters.shape),
                        "packed_shape": list(packed.shape), "data": base64.b64encode(packed.tobytes()).decode()},
            "half_width": float(r.half_width), "beta": float(r.beta), "gamma": float(r.gamma),
            "max_depth": int(r.max_depth), "plane_tol": float(PLANE_TOL)}
