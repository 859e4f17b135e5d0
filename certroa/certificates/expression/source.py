"""Turn what a user gives as V (a CasADi expression, a callable, or a formula string) into one SX expression.

    V = x[0]**2 + x[0]*x[1] + 2*x[1]**2          # SX expression of system.x_sym
    V = lambda x: ca.dot(x, ca.mtimes(P, x))      # callable of the (n, 1) SX state
    V = "x1**2 + x1*x2 + 2*x2**2"                 # formula over the state names x1..xn (whitelist parser)

A formula string goes through the case file's whitelist parser, `certroa.systems.formula.parse_expression`
(names `x1..xn` bound to the state components).  V must be a scalar, depend on the state only, and be twice
differentiable: `fabs` and `sign` are refused, since the verifier's Lie bounds use second derivatives of V.
"""

from __future__ import annotations

from typing import Callable, Union

import casadi as ca

from certroa.errors import ConfigError
from certroa.systems.formula import parse_formula as _parse

VSource = Union[ca.SX, Callable, str]


def state_names(system) -> dict[str, ca.SX]:
    """`{"x1": x[0], ...}`: the names a formula may use for the state components."""
    return {f"x{i + 1}": system.x_sym[i] for i in range(system.n)}


def parse_formula(text: str, names: dict[str, ca.SX]) -> ca.SX:
    """`text` as an SX expression over `names`, by the whitelist formula parser of the case files
    (`certroa.systems.formula`); a mistake is a `CaseError` that names it."""
    return ca.SX(_parse(text, names, what="V"))


def as_expression(system, V: VSource) -> tuple[ca.SX, str | None]:
    """`(expr, formula)`: V as a scalar SX expression of `system.x_sym`, and the formula text if V was one."""
    formula = None
    if isinstance(V, str):
        formula = V
        expr = parse_formula(V, state_names(system))
    elif callable(V) and not isinstance(V, (ca.SX, ca.MX, ca.DM)):
        expr = V(system.x_sym)
    else:
        expr = V
    if isinstance(expr, ca.MX):
        raise ConfigError("V must be an SX expression (or a callable building one from the SX state), not MX")
    try:
        expr = ca.SX(expr)
    except (NotImplementedError, TypeError, RuntimeError) as exc:
        raise ConfigError(f"V must be a CasADi SX expression, a callable or a formula string: {exc}") from None
    if expr.shape != (1, 1):
        raise ConfigError(f"V must be a scalar expression, got shape {expr.shape}")
    try:  # CasADi refuses free symbols: V may depend on the state only
        fun = ca.Function("V", [system.x_sym], [expr])
    except RuntimeError:
        raise ConfigError(f"V depends on symbols {[str(s) for s in ca.symvar(expr)]} that are not all the state "
                          f"x1..x{system.n}; substitute numbers for parameters first") from None
    ops = {fun.instruction_id(k) for k in range(fun.n_instructions())}
    if ca.OP_FABS in ops or ca.OP_SIGN in ops:
        raise ConfigError("V uses fabs/sign, so it is not twice differentiable; the verifier's bounds need a C^2 V "
                          "(write |u| as sqrt(u^2 + eps) or use a smooth form)")
    return expr, formula
