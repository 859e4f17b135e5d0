"""A region as a CasADi Function `region(x) -> (g, inside)`: `g(x) <= 0` exactly on the set, `inside` 0/1.

Sublevel sets `{x in D : V(x) <= c}`: `g = max(V(x) - c, max_i max(lo_i - x_i, x_i - hi_i))` (for finite floats
`V - c <= 0` iff `V <= c`); a ball and a box likewise; a union: the minimum over its members.  V is rebuilt as an
SX expression (the quadratic form, the tanh network, the user's expression), so CasADi users can differentiate,
generate C code or embed the set in an optimisation problem.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from certroa.errors import ConfigError

REGION_FUNCTIONS: dict = {}


def _rule(type_name: str):
    def deco(fn):
        REGION_FUNCTIONS[type_name] = fn
        return fn
    return deco


def _box_violation(x, lo, hi):
    return ca.mmax(ca.vertcat(ca.DM(lo) - x, x - ca.DM(hi)))


@_rule("ball")
def _ball(r, x):
    d = x - ca.DM(r.center)
    return ca.dot(d, d) - r.radius**2


@_rule("box")
def _box(r, x):
    return _box_violation(x, r.lo, r.hi)


@_rule("quadratic_sublevel")
def _quadratic(r, x):
    return ca.mtimes([x.T, ca.DM(r.P), x]) - r.c


@_rule("neural_sublevel")
def _neural(r, x):
    def phi(a):
        for k, (W, b) in enumerate(zip(r.net.Ws, r.net.bs, strict=True)):
            a = ca.mtimes(ca.DM(W), a) + ca.DM(b)
            a = ca.tanh(a) if k < len(r.net.Ws) - 1 else a
        return a
    e = phi(x) - phi(ca.DM.zeros(r.n))
    V = ca.dot(e, e) + r.net.eps * ca.dot(x, x)
    return ca.fmax(V - r.c, _box_violation(x, r.lo, r.hi))


@_rule("expression_sublevel")
def _expression(r, x):
    y = x if r.coords is None else ca.mtimes(ca.DM(np.linalg.inv(r.coords)), x)
    V = ca.substitute(r.expr, r.x, y)
    return ca.fmax(V - r.c, _box_violation(y, r.lo, r.hi))


@_rule("union")
def _union(r, x):
    return ca.mmin(ca.vertcat(*[member_g(m, x) for m in r.members]))


def member_g(region, x):
    fn = REGION_FUNCTIONS.get(region.type_name)
    if fn is None:
        raise ConfigError(f"a {region.type_name} region has no closed-form membership for --format casadi"
                          + (" (the GP readout's cells are certified on rasters)" if region.type_name ==
                             "lcb_readout" else "") + "; export it with --format json or --format python")
    return fn(region, x)


def region_function(region) -> ca.Function:
    """`region(x) -> (g, inside)` for an `(n, 1)` input (module docstring)."""
    x = ca.SX.sym("x", region.n)
    g = member_g(region, x)
    return ca.Function("region", [x], [g, ca.le(g, 0)], ["x"], ["g", "inside"])
