"""Quadratic proofs in linearly changed coordinates (`certroa.systems.transform.linear_change`, x = T y).

A proof for `y^T P_y y` on the y-system carries over to x: `push_exclusion` maps the x-exclusion set into y,
`pull_back_quadratic` maps the proven y-ellipsoid back to an x-ellipsoid inside it (round-off of T, T^-1 and the
products bounded), and `pulled_back_region` makes the x-region from a y-verdict.
"""

from __future__ import annotations

import numpy as np

from certroa.certificates.quadratic.certify import certificate_region
from certroa.certificates.verifier import Verdict
from certroa.errors import VerificationError
from certroa.regions import QuadraticSublevel


def _gamma(n: int) -> float:
    u = np.finfo(float).eps / 2
    return 2 * (n + 2) * u / (1 - 2 * (n + 2) * u)


def push_exclusion(system_y, exclude: QuadraticSublevel) -> QuadraticSublevel:
    """The x-exclusion `{x^T P_E x <= c_E}` as a verified set in y: `{y^T fl(T^T P_E T) y <= c'}`, with c'
    shrunk so that the set lies inside the exact image `T^-1 E` (float error of the product bounded by
    `gamma_n ||T||^2 ||P_E||`)."""
    T = np.asarray(system_y.meta["linear_change"]["T"])
    Py = T.T @ exclude.P @ T
    Py = 0.5 * (Py + Py.T)
    err = _gamma(T.shape[0]) * np.linalg.norm(np.abs(T), 2) ** 2 * np.linalg.norm(np.abs(exclude.P), 2) * 4
    lam = np.linalg.eigvalsh(Py)[0] * (1 - 1e-9)
    c = exclude.c / (1 + err / lam) * (1 - 1e-12)
    return QuadraticSublevel(Py, c, name=f"{exclude.name}_y", kind="verified", status="verified",
                             evidence={**exclude.evidence, "pushed_to": system_y.name})


def pull_back_quadratic(system_y, P_y: np.ndarray, c: float) -> tuple[np.ndarray, float]:
    """`(P_x, c_x)` with `{x^T P_x x <= c_x}` inside `T {y^T P_y y <= c}` (same set up to a ~1e-12 shrink).

    `P_x = fl(M^T P_y M)`, `M = fl(T^-1)`; the exact map is `T^-1 = (I + G) M`, `||G|| <= field_rel_error`, so
    `|x^T (P_x - T^-T P_y T^-1) x| <= eps |x|^2`, eps = product round-off + `(2 delta + delta^2) ||M||^2 ||P_y||`."""
    M = np.asarray(system_y.meta["linear_change"]["T_inv"])
    delta = float(system_y.meta.get("field_rel_error", 0.0))
    Px = M.T @ P_y @ M
    Px = 0.5 * (Px + Px.T)
    m2, p = np.linalg.norm(np.abs(M), 2) ** 2, np.linalg.norm(np.abs(P_y), 2)
    eps = (4 * _gamma(M.shape[0]) + 2 * delta + delta * delta) * m2 * p * (1 + 1e-9)
    lam = np.linalg.eigvalsh(Px)[0] * (1 - 1e-9)
    if lam <= eps:
        raise VerificationError("pull_back_quadratic: P_x is not safely positive definite; T is too ill-conditioned")
    return Px, float(c) / (1 + eps / (lam - eps)) * (1 - 1e-12)


def pulled_back_region(system_y, P_y: np.ndarray, verdict: Verdict, *, method: str, exclude=None,
                       name: str | None = None) -> QuadraticSublevel:
    """A verdict proven for `y^T P_y y` on `system_y` as a verified x-region `{x^T P_x x <= c_x}` (same set)."""
    region = certificate_region(P_y, verdict, method=method, exclude=exclude, name=name)
    Px, cx = pull_back_quadratic(system_y, P_y, verdict.c)
    ev = {**region.evidence, "coordinates": {"T": system_y.meta["linear_change"]["T"], "level_y": verdict.c,
                                             "field_rel_error": system_y.meta.get("field_rel_error", 0.0)}}
    return QuadraticSublevel(Px, cx, name=region.name, kind=region.kind, status=region.status, evidence=ev)
