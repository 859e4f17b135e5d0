"""LQR-style quadratic baseline (python-control): `V = x^T P x` from the linearisation `A = Df(0)`.

Variant used (named in results): `lyap`, `A^T P + P A = -Q` (`control.lyap(A.T, Q)`), Q = I by default.
The Riccati solution of `control.lqr` / `control.care` is *not* offered: it satisfies
`A^T P + P A = P B R^-1 B^T P - Q`, which is indefinite for the uncontrolled A (checked on Case II: two
negative eigenvalues), so its V does not decrease along the open-loop system the ROA is about.
The level is then the largest one the verifier proves (`certify.certify_quadratic`).
"""

from __future__ import annotations

import numpy as np

from certroa.errors import ConfigError

VARIANTS = ("lyap",)


def lqr_matrix(system, variant: str = "lyap", Q=None) -> np.ndarray:
    """Symmetric positive-definite P with `A^T P + P A = -Q` (python-control), Q = I by default."""
    import control

    if variant not in VARIANTS:
        raise ConfigError(f"LQR variant must be one of {VARIANTS}, got {variant!r}")
    Q = np.eye(system.n) if Q is None else np.asarray(Q, float)
    if Q.shape != (system.n, system.n) or np.linalg.eigvalsh(0.5 * (Q + Q.T))[0] <= 0:
        raise ConfigError(f"Q must be a positive-definite ({system.n}, {system.n}) matrix")
    P = np.asarray(control.lyap(system.A.T, Q))
    P = 0.5 * (P + P.T)
    if np.linalg.eigvalsh(P)[0] <= 0:
        raise ConfigError("P is not positive definite; is the linearisation Hurwitz?")
    return P
