"""A verified ellipsoid around the SEP from the linearisation and a Taylor-remainder bound.

With `A = Df(0)`, `A^T P + P A = -Q` and `V(x) = x^T P x`:

    Vdot(x) = 2 x^T P f(x) = -x^T Q x + 2 x^T P r(x),   r(x) = f(x) - A x,
    ||r(x)||_2 <= (B2 / 2) ||x||_2^2   with  B2 >= sup_{||y|| <= rho} ||D2f(y)||  (integral Taylor remainder),

so `Vdot(x) <= -||x||^2 (lambda_min(Q) - ||P|| B2 ||x||) < 0` for `0 < ||x|| < r* = lambda_min(Q) / (||P|| B2)`.
The sublevel set `E = {V <= lambda_min(P) r^2}` with `r = min(rho, r*)` lies in the ball `||x|| <= r`, is
positively invariant and every trajectory in it converges to the SEP: E is in the region of attraction.

B2 is the rigorous interval bound of `systems.bounds` (never sampled).  The eigenvalues of the computed
P and Q are taken with a relative slack of `1e-9` to cover LAPACK round-off.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from certroa.errors import ModelError
from certroa.regions import QuadraticSublevel
from certroa.systems.bounds import bounds_ball
from certroa.systems.system import System

_EIG_SLACK = 1e-9


def lyapunov_matrix(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Symmetric P solving `A^T P + P A = -Q` (scipy), checked positive definite."""
    P = scipy.linalg.solve_continuous_lyapunov(A.T, -Q)
    P = 0.5 * (P + P.T)
    if np.min(np.linalg.eigvalsh(P)) <= 0:
        raise ModelError("Lyapunov equation gave a P that is not positive definite; is Df(0) Hurwitz?")
    return P


def sep_neighbourhood(system: System, Q: np.ndarray | None = None, rho: float = 1.0, shrink: float = 0.98,
                      iterations: int = 6) -> QuadraticSublevel:
    """Verified ellipsoid `{x^T P x <= c0}` around the SEP (a Region of kind `verified`).

    Args:
        system: the system; its `A` must be Hurwitz.
        Q: positive-definite weight of the Lyapunov equation (default identity).
        rho: initial radius of the ball on which the second-derivative bound is taken.
        shrink: the radius used is `shrink * r*`, keeping a strict decrease margin.
        iterations: fixed-point rounds of `rho <- min(rho, shrink r*)` (B2 shrinks with rho).
    """
    n = system.n
    Q = np.eye(n) if Q is None else np.asarray(Q, float)
    P = lyapunov_matrix(system.A, Q)
    Qc = -(system.A.T @ P + P @ system.A)  # the Q this P really certifies, after round-off
    lam_q = np.min(np.linalg.eigvalsh(0.5 * (Qc + Qc.T))) * (1 - _EIG_SLACK)
    p_norm = np.max(np.linalg.eigvalsh(P)) * (1 + _EIG_SLACK)
    lam_p = np.min(np.linalg.eigvalsh(P)) * (1 - _EIG_SLACK)
    if lam_q <= 0:
        raise ModelError("the linearisation's Lyapunov decrease is not strict; cannot certify a SEP neighbourhood")
    r = rho
    for _ in range(iterations):
        b2 = bounds_ball(system, r).d2f
        r_star = lam_q / (p_norm * b2) if b2 > 0 else np.inf
        if r_star >= r:
            break
        r = shrink * r_star
    else:
        b2 = bounds_ball(system, r).d2f
        if lam_q / (p_norm * b2) < r:
            raise ModelError("Taylor bound did not settle; the SEP neighbourhood could not be certified")
    c0 = lam_p * r * r
    evidence = {"method": "linearisation Lyapunov + Taylor remainder", "radius": r, "B2": b2,
                "lambda_min_Q": lam_q, "norm_P": p_norm, "Q": Q}
    return QuadraticSublevel(P, c0, name="sep_neighbourhood", kind="verified", status="verified", evidence=evidence)
