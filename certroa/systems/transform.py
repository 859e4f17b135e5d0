"""Linear changes of coordinates `x = T y`, built by CasADi substitution (one graph stays the source of truth).

    f_y(y) = M f(T y),   M = fl(T^-1)   (T, M float64 matrices, constants of the new graph)

The new System's numpy / torch / interval evaluators replay this substituted graph, so every rigorous
bound in y still comes from the CasADi graph of f.  M is the float inverse of T, not the exact one: the true
y-dynamics are `y' = T^-1 f(T y) = (M T)^-1 f_y(y) = (I + G) f_y(y)` with

    ||G||_2 <= delta = d0 / (1 - d0),   d0 >= ||I - M T||_2   (float residual + the gamma_n bound of its round-off).

`delta` is stored as `meta["field_rel_error"]`; the verifier adds `delta sup||grad V|| sup||f_y||` to every
cell bound of `Vdot`, so a proof in y holds for the exact conjugate of the x-system.  A set S_y proven in y
is the set `T S_y` in x (`to_x`), the same set; `to_y` maps states the other way.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from certroa.errors import ModelError
from certroa.systems.system import System

_U = np.finfo(float).eps / 2


def inverse_error(T: np.ndarray, M: np.ndarray) -> float:
    """Rigorous `delta >= ||(M T)^-1 - I||_2` for float matrices T, M (module docstring)."""
    n = T.shape[0]
    R = np.eye(n) - M @ T
    gamma = (n + 2) * _U / (1 - (n + 2) * _U)  # round-off of the float product and the subtraction
    d0 = (np.linalg.norm(R, "fro") + gamma * np.linalg.norm(np.abs(M) @ np.abs(T), "fro") + n * _U) * (1 + 1e-12)
    if not d0 < 0.5:
        raise ModelError("the change of coordinates T is numerically singular; pick a better-conditioned T")
    return float(d0 / (1 - d0) * (1 + 1e-12))


def linear_change(system: System, T, name: str | None = None) -> System:
    """The system in coordinates `y` with `x = T y`: `y' = T^-1 f(T y)` (module docstring).

    Args:
        system: the x-system.
        T: `(n, n)` invertible float64 matrix.
        name: name of the new system (default `<name>_linear_change`).

    Returns a `System` whose `meta["linear_change"]` holds `T`, `T_inv` (nested lists), `parent` and
    `parent_fingerprint`, and
    whose `meta["field_rel_error"]` is the relative field error `delta` the verifier accounts for.
    Evaluation windows and stage settings are carried unchanged (they describe the x-system).
    """
    T = np.asarray(T, dtype=np.float64)
    n = system.n
    if T.shape != (n, n) or not np.all(np.isfinite(T)):
        raise ModelError(f"T must be a finite ({n}, {n}) matrix, got shape {T.shape}")
    M = np.linalg.inv(T)
    delta = inverse_error(T, M)
    y = ca.vertcat(*[ca.SX.sym(f"y{i + 1}") for i in range(n)])
    f_sub = ca.substitute(system.f_expr, system.x_sym, ca.mtimes(ca.DM(T), y))
    f_y = ca.mtimes(ca.DM(M), f_sub)
    meta = dict(system.meta)
    # the parent's fingerprint: a proof made in y is recorded for the x-system (`certificates.records`)
    meta["linear_change"] = {"T": T.tolist(), "T_inv": M.tolist(), "parent": system.name,
                             "parent_fingerprint": system.fingerprint}
    # a parent error G1 (x' = (I + G1) f_graph) becomes T^-1 G1 T in y: the factors compose
    parent = float(system.meta.get("field_rel_error", 0.0)) * np.linalg.cond(T) * (1 + 1e-9)
    meta["field_rel_error"] = (1 + delta) * (1 + parent) - 1 + delta * 1e-9
    return System(y, f_y, name or f"{system.name}_linear_change", state_names=[f"y{i + 1}" for i in range(n)],
                  evaluation=system.evaluation, meta=meta, settings=system.settings)


def to_x(system_y: System, Y: np.ndarray) -> np.ndarray:
    """States `x = T y` of the parent system, `(m, n)` -> `(m, n)` (float)."""
    T = np.asarray(system_y.meta["linear_change"]["T"])
    return np.asarray(Y, float) @ T.T


def to_y(system_y: System, X: np.ndarray) -> np.ndarray:
    """States `y = T^-1 x` in the new coordinates, `(m, n)` -> `(m, n)` (float)."""
    M = np.asarray(system_y.meta["linear_change"]["T_inv"])
    return np.asarray(X, float) @ M.T
