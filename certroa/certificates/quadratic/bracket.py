"""A tight upper bracket of the provable level of `V = x^T P x`: the lowest level found with a state where `Vdot >= 0`.

Why: the level bisection (`levels.largest_level`) pays one verifier call per level tried, and in n = 6 each call
costs 10-40 CPU s.  The sampled decrease limit (`optimised.sampled_level`) brackets it from above, but uniform
samples of a 6-D ellipsoid seldom come near the first state where the decrease fails: measured on Case III, the
sampled bracket was 2.0x (lqr) and 1.4x (optimised quadratic) above the level the verifier refuted, so the
bisection spent 6 and 4 calls (106 and 123 CPU s) finding what a local minimisation gives in 0.1 s.

The bracket: from the failing samples of lowest V (states outside the SEP exclusion with `Vdot(x) >= 0`), a local
minimisation of `V(x)` subject to `Vdot(x) = 2 x^T P f(x) >= 0` (scipy SLSQP, an established constrained
optimiser; the gradient of the constraint from `System.jacobian`).  A solution is kept only if, at the float point
returned (nudged outward along x until the constraint holds), `Vdot >= 0` and the point lies outside the
exclusion: the level `V(x*)` then holds a state where V does not decrease, so no level at or above it can be
proven.  Nothing here is claimed: the result only bounds the search from above (`c_upper`), and every level the
bisection returns is still proven by the verifier.  A local minimiser may miss the global one; then the bracket is
only less tight and the bisection goes below it as before.
"""

from __future__ import annotations

import warnings

import numpy as np

from certroa.certificates.quadratic.optimised import ellipsoid_samples

#: minimisations started (the failing samples of lowest V), and the float nudges tried to make `Vdot >= 0` hold
STARTS = 8
NUDGES = np.geomspace(1e-12, 1e-3, 19)


def _vdot(system, P: np.ndarray, X: np.ndarray) -> np.ndarray:
    return 2.0 * np.einsum("mi,ij,mj->m", X, P, system.f(X))


def failing_point(system, P: np.ndarray, x: np.ndarray, exclude) -> np.ndarray | None:
    """`x (1 + t)` for the smallest tried nudge t with `Vdot >= 0` outside `exclude` (float), or None."""
    X = x[None, :] * (1.0 + np.concatenate([[0.0], NUDGES]))[:, None]
    ok = (_vdot(system, P, X) >= 0) & ~np.asarray(exclude.contains(X), bool)
    return X[int(np.argmax(ok))] if np.any(ok) else None


def decrease_limit(system, P: np.ndarray, c_sampled: float, exclude, rng, m: int = 20_000,
                   starts: int = STARTS) -> tuple[float, np.ndarray | None]:
    """`(c, x)`: `c <= c_sampled` the lowest level found with a state `x` (`V(x) = c`, `Vdot(x) >= 0`, outside
    `exclude`), or `(c_sampled, None)` when no minimisation improves it.  `m` samples of `{V <= 2 c_sampled}`
    (seeded by `rng`) give the starts."""
    from scipy.optimize import minimize

    P = np.asarray(P, float)
    X = ellipsoid_samples(P, 2.0 * c_sampled, m, rng)
    V = np.einsum("mi,ij,mj->m", X, P, X)
    bad = np.flatnonzero((_vdot(system, P, X) >= 0) & ~np.asarray(exclude.contains(X), bool))
    best, best_x = float(c_sampled), None
    con = {"type": "ineq", "fun": lambda x: _vdot(system, P, x[None])[0],
           "jac": lambda x: 2.0 * P @ system.f(x[None])[0] + 2.0 * system.jacobian(x[None])[0].T @ (P @ x)}
    for i in bad[np.argsort(V[bad], kind="stable")[:starts]]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = minimize(lambda x: x @ P @ x, X[i], jac=lambda x: 2.0 * P @ x, constraints=[con],
                           method="SLSQP", options={"maxiter": 200})
        x = failing_point(system, P, np.asarray(res.x, float), exclude)
        if x is not None and float(x @ P @ x) < best:
            best, best_x = float(x @ P @ x), x
    return best, best_x
