"""A system from any user vector field written with CasADi operations.

Two ways in:
    * `generic(lambda x: ca.vertcat(x[1], -ca.sin(x[0]) - 0.5 * x[1]), n=2)` in Python;
    * a case file with `kind = "generic"`, `equations = ["x2", "-sin(x1) - 0.5*x2"]` and an optional
      `[system.params]` table; each equation is parsed by the whitelist of `systems.formula` (never `eval`):
      numbers, `pi`, x1..xn, the parameters, `+ - * / **` and the functions in `FUNCTIONS`.
The origin must be the equilibrium of interest (shift coordinates before).
"""

from __future__ import annotations

import math
from typing import Callable

import casadi as ca

from certroa.errors import CaseError
from certroa.systems.formula import FUNCTIONS, RESERVED, parse_formula
from certroa.systems.system import EvaluationSettings, System, symbols


def generic(field: Callable[[ca.SX], ca.SX], n: int, name: str = "generic",
            evaluation: EvaluationSettings | None = None, settings: dict | None = None,
            state_names: list[str] | None = None, state_units: list[str] | None = None) -> System:
    """Wrap `field(x) -> (n, 1) SX` for an `(n, 1)` SX state as a System (names and units label figures)."""
    x = symbols(n)
    f = field(x)
    if isinstance(f, (list, tuple)):
        f = ca.vertcat(*f)
    f = ca.SX(f)
    return System(x, f, name, state_names=state_names, evaluation=evaluation,
                  meta={"kind": "generic"}, settings=settings, state_units=state_units)


def from_equations(equations: list[str], params: dict[str, float] | None = None, name: str = "generic",
                   evaluation: EvaluationSettings | None = None, settings: dict | None = None,
                   state_names: list[str] | None = None, state_units: list[str] | None = None) -> System:
    """System from strings such as `"x2"`, `"-sin(x1) - D*x2"` (states are x1..xn; `state_names` and
    `state_units` only label output, the equations always use x1..xn)."""
    if not isinstance(equations, (list, tuple)) or not equations or not all(isinstance(e, str) for e in equations):
        raise CaseError(f"{name}: 'equations' must be a non-empty list of strings, one per state")
    n = len(equations)
    if params is not None and not isinstance(params, dict):
        raise CaseError(f"{name}: 'params' must be a table of numbers, e.g. params = {{ c = 0.5 }}")
    params = dict(params or {})
    states = {f"x{i + 1}" for i in range(n)}
    for k, v in params.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise CaseError(f"{name}: parameter {k!r} must be a number, got {v!r}")
        if not math.isfinite(v):
            raise CaseError(f"{name}: parameter {k!r} must be a finite number, got {v!r}")
        if not (isinstance(k, str) and k.isidentifier()) or k in RESERVED or k in states:
            raise CaseError(f"{name}: parameter name {k!r} is not allowed (a name, not x1..x{n}, "
                            f"pi or a function in {sorted(FUNCTIONS)})")

    def field(x):
        ns = {**{k: float(v) for k, v in params.items()}, **{f"x{i + 1}": x[i] for i in range(n)}}
        return ca.vertcat(*[parse_formula(eq, ns, what=f"{name}: cannot parse equation {i + 1} {eq!r}")
                            for i, eq in enumerate(equations)])

    for key, labels in (("state_names", state_names), ("state_units", state_units)):
        if labels is not None and (not isinstance(labels, list) or len(labels) != n
                                   or not all(isinstance(v, str) for v in labels)):
            raise CaseError(f"{name}: {key!r} must be a list of {n} strings, one per state")
    sys_ = generic(field, n, name, evaluation, settings, state_names, state_units)
    sys_.meta.update({"equations": list(equations), "params": params})
    return sys_
