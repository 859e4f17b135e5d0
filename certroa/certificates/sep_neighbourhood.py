"""A verified ellipsoid around the SEP: a linearisation Lyapunov function and a Taylor bound around the equilibrium.

f(0) is not exactly 0 in float, so the proof is built around the true equilibrium x* (`System.equilibrium_box`,
an interval Krawczyk proof; `|x*| <= r_eq`, typically 1e-15).  With `A` the float Jacobian `System.A`,
`A^T P + P A = -Q` solved for a float P, `u = x - x*` and `W(x) = u^T P u`:

    f(x) = f(x) - f(x*) = A u + (Df(x*) - A) u + int_0^1 (1 - t) D2f(x* + t u)[u, u] dt,
    ||f(x) - A u|| <= e1 ||u|| + (B2 / 2) ||u||^2,
        e1 >= sup_{y in eq. box} ||Df(y) - A||,   B2 >= sup_{||y|| <= r + r_eq} ||D2f(y)||   (rigorous intervals),
    Wdot(x) = 2 u^T P f(x) = -u^T Qc u + 2 u^T P (f(x) - A u) <= -||u||^2 (lam_q - 2 ||P|| e1 - ||P|| B2 ||u||),

with `Qc = -(A^T P + P A)` in exact arithmetic and `lam_q` a rigorous lower bound of its smallest eigenvalue.  So
`Wdot < 0` for `0 < ||u|| < r* = (lam_q - 2 ||P|| e1) / (||P|| B2)`, and `E* = {W <= lambda_min(P) r^2}`,
`r = min(rho, shrink r*)`, lies in the ball `||u|| <= r`: it is positively invariant and every trajectory in it
converges to x*.  The region returned is the origin-centred `E = {x^T P x <= c0}` inscribed in E* for every x* of
the box:

    sqrt(c0) = sqrt(lambda_min(P)) r - sqrt(||P||) r_eq   (so ||P^1/2 (x - x*)|| <= sqrt(c0) + sqrt(||P||) r_eq),

so E lies in the ROA of x* and contains x* in its interior (`c0 > ||P|| r_eq^2` is checked); E itself need not be
positively invariant (the verifier does not need it).  A non-finite B2 (the interval replay overflowed) is no
bound: the radius is halved and B2 taken again, and without a finite B2 no neighbourhood is claimed.

Round-off: eigenvalues get a relative slack of `1e-9` plus `8 n eps ||M||` (LAPACK's backward error), and the
float products `A^T P`, `P A` an elementwise `2 (n + 2) eps (|A|^T |P| + |P| |A|)`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from certroa.digest import array_digest
from certroa.errors import ModelError, VerificationError
from certroa.regions import QuadraticSublevel
from certroa.regions.proof import ProofRecord, subject_digest
from certroa.systems.bounds import bounds_ball, offset_norm
from certroa.systems.system import System

_EIG_SLACK = 1e-9
_EPS = np.finfo(np.float64).eps


def lyapunov_matrix(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Symmetric P solving `A^T P + P A = -Q` (scipy), checked positive definite."""
    P = scipy.linalg.solve_continuous_lyapunov(A.T, -Q)
    P = 0.5 * (P + P.T)
    if np.min(np.linalg.eigvalsh(P)) <= 0:
        raise ModelError("Lyapunov equation gave a P that is not positive definite; is Df(0) Hurwitz?")
    return P


def _eig_bounds(M: np.ndarray, err: float = 0.0) -> tuple[float, float]:
    """Rigorous `(lower bound of lambda_min, upper bound of lambda_max)` of the symmetric M + E, `||E||_2 <= err`."""
    ev = np.linalg.eigvalsh(M)
    slack = 8 * M.shape[0] * _EPS * float(np.max(np.abs(ev))) + err
    return (float(ev[0] - _EIG_SLACK * abs(ev[0]) - slack), float(ev[-1] + _EIG_SLACK * abs(ev[-1]) + slack))


def _product_error(A: np.ndarray, P: np.ndarray) -> float:
    """`||Qc_exact - fl(Qc)||_2` bound for `Qc = -(A^T P + P A)` and its symmetrisation (module docstring)."""
    n = A.shape[0]
    aA, aP = np.abs(A), np.abs(P)
    return float(2 * (n + 2) * _EPS * np.linalg.norm(aA.T @ aP + aP @ aA, 2) * (1 + 1e-9))


def _up(v: float) -> float:
    return float(np.nextafter(np.nextafter(v, np.inf), np.inf))


def taylor_margin(system: System, P: np.ndarray) -> dict:
    """The rigorous constants of the Taylor proof for this P (module docstring): `lam_q`, `lam_p`, `p_norm`, `e1`,
    `margin = lam_q - 2 ||P|| e1` (shrunk), the equilibrium box and `r_eq`.  ModelError when no equilibrium is
    proven near the origin or the linear decrease is not strict."""
    A = system.A
    eq_lo, eq_hi = system.equilibrium_box  # ModelError when no equilibrium is proven
    Qc = -(A.T @ P + P @ A)  # the Q this P really certifies, after round-off
    lam_q, _ = _eig_bounds(0.5 * (Qc + Qc.T), _product_error(A, P))
    lam_p, p_norm = _eig_bounds(P)
    e1 = float(offset_norm(system, A, eq_lo[None], eq_hi[None])[0])
    margin = (lam_q - 2.0 * p_norm * e1) * (1 - 4 * _EPS)
    if not (lam_p > 0 and margin > 0):
        raise ModelError("the linearisation's Lyapunov decrease is not strict; cannot certify a SEP neighbourhood")
    return {"lam_q": lam_q, "lam_p": lam_p, "p_norm": p_norm, "e1": e1, "margin": margin, "eq_lo": eq_lo,
            "eq_hi": eq_hi, "r_eq": system.equilibrium_radius}


def radius_bound(system: System, k: dict, r: float) -> tuple[float, float]:
    """`(B2, r*)` on the ball of radius r around x*; r* = 0 when B2 is not finite (no bound)."""
    b2 = bounds_ball(system, _up(r + k["r_eq"])).d2f
    if not np.isfinite(b2):
        return b2, 0.0
    return b2, (k["margin"] / (k["p_norm"] * b2) * (1 - 4 * _EPS) if b2 > 0 else np.inf)


def inscribed_level(k: dict, r: float) -> float:
    """`c0` of the origin-centred ellipsoid inside E* for every x* of the equilibrium box (0.0 when none)."""
    s = np.sqrt(k["lam_p"]) * r * (1 - 4 * _EPS) - np.sqrt(k["p_norm"]) * k["r_eq"] * (1 + 4 * _EPS)
    return float(s * s * (1 - 4 * _EPS)) if s > 0 else 0.0


def sep_neighbourhood(system: System, Q: np.ndarray | None = None, rho: float = 1.0, shrink: float = 0.98,
                      iterations: int = 6) -> QuadraticSublevel:
    """Verified ellipsoid `{x^T P x <= c0}` around the SEP (a Region of kind `verified` with a "sep_taylor" proof
    record: level, radius, B2, equilibrium box, the digest of P; module docstring).

    Args:
        system: the system; its `A` must be Hurwitz and it must have a proven equilibrium near the origin.
        Q: positive-definite weight of the Lyapunov equation (default identity).
        rho: initial radius of the ball on which the second-derivative bound is taken.
        shrink: the radius used is `shrink * r*`, keeping a strict decrease margin.
        iterations: fixed-point rounds of `rho <- min(rho, shrink r*)` (B2 shrinks with rho).

    Raises:
        ModelError: no equilibrium is proven near the origin, or the linear decrease is not strict.
        VerificationError: the Taylor bound gives no radius (non-finite B2 on every ball tried, or no fixed point).
    """
    n = system.n
    Q = np.eye(n) if Q is None else np.asarray(Q, float)
    P = lyapunov_matrix(system.A, Q)
    k = taylor_margin(system, P)
    r = float(rho)
    for _ in range(iterations):
        b2, r_star = radius_bound(system, k, r)
        if r_star >= r:
            break
        r = 0.5 * r if not np.isfinite(b2) else shrink * r_star
    else:
        b2, r_star = radius_bound(system, k, r)
        if not r_star >= r:
            raise VerificationError(f"{system.name}: the Taylor bound did not settle (B2 = {b2:.3g} on the ball of "
                                    f"radius {r:.3g}); the SEP neighbourhood could not be certified")
    c0, r_eq = inscribed_level(k, r), k["r_eq"]
    if not c0 > _up(k["p_norm"] * r_eq * r_eq):
        raise VerificationError(f"{system.name}: the SEP neighbourhood (radius {r:.3g}) does not contain the "
                                f"equilibrium box (radius {r_eq:.3g}) in its interior")
    eq_box = [k["eq_lo"].tolist(), k["eq_hi"].tolist()]
    evidence = {"method": "linearisation Lyapunov + Taylor remainder around the proven equilibrium", "radius": r,
                "B2": b2, "lambda_min_Q": k["lam_q"], "norm_P": k["p_norm"], "Q": Q, "jacobian_offset": k["e1"],
                "equilibrium_box": eq_box, "equilibrium_radius": r_eq}
    region = QuadraticSublevel(P, c0, name="sep_neighbourhood", evidence=evidence)
    claim = {"statement": "every trajectory from the ellipsoid converges to the unique equilibrium x* in the box: "
                          "W = (x - x*)^T P (x - x*) decreases on ||x - x*|| <= radius (Taylor bound with B2 >= "
                          "sup||D2f|| on that ball), and {x^T P x <= level} lies in {W <= lambda_min(P) radius^2}",
             "level": c0, "radius": r, "B2": float(b2), "equilibrium_box": eq_box, "P": array_digest(P)}
    details = {"lambda_min_Q": k["lam_q"], "norm_P": k["p_norm"], "jacobian_offset": k["e1"],
               "equilibrium_radius": r_eq}
    rec = ProofRecord("sep_taylor", system.fingerprint, subject_digest(region), claim, details)
    return QuadraticSublevel(P, c0, name="sep_neighbourhood", kind="verified", status="verified", evidence=evidence,
                             proof=rec)
