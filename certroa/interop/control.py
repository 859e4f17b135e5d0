"""python-control interop: a `System` as `control.nlsys`, and a `control.nlsys` whose update function CasADi can
trace as a `System`.

    sys = to_nlsys(certroa.load_case("case2"))        # updfcn(t, x, u, params) = f(x); outputs = states
    control.linearize(sys, np.zeros(sys.nstates), []) # the linearisation certroa's LQR baseline uses
    system = from_nlsys(sys_of_yours, u=u0)           # certroa's verifier, oracle, expansion on your model

`from_nlsys` calls `sys.updfcn(t, x, u, params)` once with CasADi SX symbols (x an object array of SX scalars, t
a symbol): numpy's elementwise functions (np.sin, np.exp, ...), arithmetic and `**` on these trace into one
expression, which becomes the System's single source of truth (numpy, torch and interval bounds replay it).  An
update function that branches on the state, calls `math`/scipy functions or writes into float arrays cannot be
traced; `from_nlsys` then raises a ModelError saying why (write such a model with `certroa.systems.generic`).
"""

from __future__ import annotations

import warnings

import casadi as ca
import numpy as np

from certroa.errors import ModelError
from certroa.systems.system import System
from certroa.systems.tape import Tape


def to_nlsys(system: System, name: str | None = None):
    """`control.nlsys` of `system`: n states (its names), no inputs, outputs = states, `updfcn(t, x, u, params)`.

    The update function evaluates `system.f` on numbers and substitutes CasADi symbols into the System's
    expression, so `from_nlsys(to_nlsys(s))` gives back the same vector field."""
    import control

    def updfcn(t, x, u, params):
        x = np.asarray(x)
        if x.dtype == object:  # CasADi symbols (from_nlsys): the expression itself
            return ca.substitute(system.f_expr, system.x_sym, ca.vertcat(*x.ravel()))
        return system.f(np.asarray(x, dtype=np.float64).reshape(1, system.n))[0]

    names = [f"x{i + 1}" for i in range(system.n)]
    return control.nlsys(updfcn, None, states=names, inputs=0, outputs=names, name=name or system.name, params={})


def from_nlsys(sys, u=None, params: dict | None = None, name: str | None = None, equilibrium=None,
               settings=None) -> System:
    """The `System` `x' = updfcn(t, x, u, params)` of a continuous-time `control.nlsys`, traced with CasADi.

    Args:
        sys: a `control.NonlinearIOSystem` (or any object with `updfcn`, `nstates`, `ninputs`, `dt`, `params`).
        u: the constant input `(ninputs,)` the autonomous system is taken at (default zeros).
        params: parameters passed to `updfcn` (over `sys.params`).
        equilibrium: the stable equilibrium `x*` `(n,)`; states are shifted so that it is the origin (default:
            the origin already is one).
        settings: the stages' settings (`CaseSettings`; default the defaults).
    Raises:
        ModelError: discrete time, a time-varying field, or an update function CasADi cannot trace (the message
            says which), or no stable equilibrium at the origin.
    """
    if getattr(sys, "dt", 0) not in (0, None):
        raise ModelError(f"{getattr(sys, 'name', 'nlsys')}: a discrete-time system (dt = {sys.dt}); certroa "
                         "certifies regions of attraction of continuous-time x' = f(x)")
    n, m = int(sys.nstates), int(sys.ninputs)
    u = np.zeros(m) if u is None else np.asarray(u, float).reshape(m)
    p = {**(getattr(sys, "params", None) or {}), **(params or {})}
    x = ca.SX.sym("x", n)
    t = ca.SX.sym("t")
    xs = np.array([x[i] for i in range(n)], dtype=object)
    label = name or getattr(sys, "name", None) or "nlsys"
    try:
        with warnings.catch_warnings():  # casadi's notice about numpy functions on symbols: expected here
            warnings.simplefilter("ignore", FutureWarning)
            out = sys.updfcn(t, xs, u, p)
        f = out if isinstance(out, ca.SX) else ca.vertcat(*[ca.SX(e) for e in np.asarray(out, dtype=object).ravel()])
    except Exception as exc:  # any failure of user code on symbols: say why, and what works
        raise ModelError(f"{label}: CasADi cannot trace the update function ({type(exc).__name__}: {exc}). "
                         "from_nlsys calls updfcn(t, x, u, params) with symbols: use numpy's elementwise functions "
                         "(np.sin, np.cos, np.exp, np.tanh, ...), arithmetic and ** on x; no if/else on the state, "
                         "no math/scipy functions, no writing into float arrays. Otherwise build the System with "
                         "certroa.systems.generic") from None
    if f.shape != (n, 1):
        raise ModelError(f"{label}: updfcn returned {f.shape[0] * f.shape[1]} values for {n} states")
    consts = [c for *_, c in Tape(ca.vertcat(x, t), f).instructions() if c is not None]
    if any(np.isnan(c) for c in consts):  # math.sin(symbol), float(symbol): casadi turns the symbol into NaN
        raise ModelError(f"{label}: CasADi cannot trace the update function: it turned a symbol into a number "
                         "(NaN in the traced expression; math.* functions and float() do that). Use numpy's "
                         "functions (np.sin, np.exp, ...) on x, or build the System with certroa.systems.generic")
    if ca.depends_on(f, t):
        raise ModelError(f"{label}: the update function depends on t; certroa needs an autonomous x' = f(x)")
    if equilibrium is not None:
        f = ca.substitute(f, x, x + ca.DM(np.asarray(equilibrium, float).reshape(n)))
    return System(x, f, label, meta={"kind": "generic", "source": "python-control nlsys", "u": u.tolist(),
                                     "equilibrium": None if equilibrium is None else list(map(float, equilibrium))},
                  settings=settings)
