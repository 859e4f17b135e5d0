"""The "LQR" quadratic baseline (python-control): `V = x^T P x` from the linearisation `A = Df(0)`.

What "LQR" means in certroa's tables (variant `lyap`, the default, the paper's baseline as certroa reads it):
P is the Lyapunov function of the linearisation, `A^T P + P A = -Q` solved by `control.lyap(A.T, Q)`, Q = I by
default.  It is not the Riccati solution of `control.lqr`: the system certroa certifies has no input, and the
Lyapunov P is the one whose V provably decreases along the linearisation.  The level is the largest one the
verifier proves (`certify.certify_quadratic`).

Variant `lqr` offers `control.lqr` with a stated input matrix B as another candidate P: the Riccati P of the
closed loop `x' = (A - B K) x`, `A^T P + P A = P B R^-1 B^T P - Q`.  Along the open-loop system that certroa
certifies, `d/dt x^T P x = x^T (P B R^-1 B^T P - Q) x` near the SEP, which is indefinite whenever B R^-1 B^T
outweighs Q in some direction (Case II with B on the frequency equations: two positive and two negative
eigenvalues).  Such a V increases along some directions arbitrarily close to the SEP, so the verifier can prove
no level beyond the exclusion set around the SEP: `certify_quadratic` then refutes it (raises VerificationError)
or proves only a set inside that exclusion.  Like any candidate it is proven or refuted, never trusted.
"""

from __future__ import annotations

import numpy as np

from certroa.errors import ConfigError

VARIANTS = ("lyap", "lqr")


def _posdef(M, n: int, what: str) -> np.ndarray:
    M = np.asarray(M, float)
    if M.shape != (n, n) or not np.allclose(M, M.T) or np.linalg.eigvalsh(0.5 * (M + M.T))[0] <= 0:
        raise ConfigError(f"{what} must be a symmetric positive-definite ({n}, {n}) matrix")
    return 0.5 * (M + M.T)


def lqr_matrix(system, variant: str = "lyap", Q=None, B=None, R=None) -> np.ndarray:
    """Symmetric positive-definite P of a quadratic candidate `V = x^T P x` (module docstring).

    Args:
        variant: `"lyap"`: `A^T P + P A = -Q` (`control.lyap`); `"lqr"`: the Riccati P of `control.lqr(A, B, Q, R)`.
        Q: `(n, n)` state weight, default I.
        B: `(n, m)` input matrix, required for `"lqr"` (e.g. a power injection into each frequency equation).
        R: `(m, m)` input weight, default I.
    Raises:
        ConfigError: an unknown variant, a missing or misshaped B, weights that are not positive definite, or
            a P that is not positive definite.
    """
    import control

    if variant not in VARIANTS:
        raise ConfigError(f"LQR variant must be one of {VARIANTS}, got {variant!r}")
    n = system.n
    Q = np.eye(n) if Q is None else _posdef(Q, n, "Q")
    if variant == "lyap":
        if B is not None or R is not None:
            raise ConfigError("B and R belong to variant 'lqr'; variant 'lyap' solves A^T P + P A = -Q")
        P = np.asarray(control.lyap(system.A.T, Q))
    else:
        if B is None:
            raise ConfigError("variant 'lqr' needs the input matrix B (n, m): which states an input drives")
        B = np.asarray(B, float).reshape(n, -1)
        R = np.eye(B.shape[1]) if R is None else _posdef(R, B.shape[1], "R")
        _, P, _ = control.lqr(system.A, B, Q, R)
        P = np.asarray(P)
    P = 0.5 * (P + P.T)
    if np.linalg.eigvalsh(P)[0] <= 0:
        raise ConfigError("P is not positive definite; is the linearisation Hurwitz (and (A, B) stabilisable)?")
    return P
