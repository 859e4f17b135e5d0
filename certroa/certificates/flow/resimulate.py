"""Re-simulate states where the oracle's label contradicts a proven box: a proven box is never overruled silently.

`resimulate(system, X, K, horizon)` integrates each state with scipy's DOP853 at rtol 1e-12, atol 1e-14 up to
`horizon` (default 10x the oracle's T_max) and reports, per state, whether the trajectory entered K, its final and
largest norm, and a verdict: `stable` (entered K, or ended within `eps_s` of the SEP), `unstable` (left the
`rho_max` ball) or `undecided`.  A `stable` verdict means the oracle's label was a labelling error at the
boundary; an `unstable` verdict contradicts a proof and must be reported as a bug.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp


@dataclass(frozen=True)
class Resimulation:
    """Per-state results (`(m,)` arrays) and the settings used."""

    verdict: np.ndarray
    entered_K: np.ndarray
    t_entry: np.ndarray
    final_norm: np.ndarray
    max_norm: np.ndarray
    horizon: float

    def summary(self) -> dict:
        return {"horizon_s": self.horizon, "states": int(self.verdict.size),
                **{v: int(np.sum(self.verdict == v)) for v in ("stable", "unstable", "undecided")}}


def resimulate(system, X, K, horizon: float | None = None, rho_max: float = 5.0, eps_s: float = 0.05,
               rtol: float = 1e-12, atol: float = 1e-14) -> Resimulation:
    """High-precision re-simulation of the states X `(m, n)` (module docstring)."""
    if horizon is None:
        from certroa.settings import OracleSettings

        horizon = 10.0 * float(OracleSettings.from_system(system).t_max)
    X = np.atleast_2d(np.asarray(X, float))
    m = X.shape[0]
    verdict = np.full(m, "undecided", dtype=object)
    entered, t_entry = np.zeros(m, bool), np.full(m, np.nan)
    final, biggest = np.zeros(m), np.zeros(m)

    def leave(_t, x):
        return rho_max - np.linalg.norm(x)

    leave.terminal = True
    for k in range(m):
        sol = solve_ivp(lambda _t, x: system.f(x[None])[0], (0.0, horizon), X[k], method="DOP853", rtol=rtol,
                        atol=atol, events=leave, dense_output=False, max_step=1.0)
        Y = sol.y.T
        inK = K.contains(Y)
        norms = np.linalg.norm(Y, axis=1)
        final[k], biggest[k] = norms[-1], norms.max()
        if inK.any():
            entered[k], t_entry[k] = True, sol.t[int(np.argmax(inK))]
        if sol.status == 1 or biggest[k] >= rho_max:
            verdict[k] = "unstable"
        elif entered[k] or final[k] < eps_s:
            verdict[k] = "stable"
    return Resimulation(verdict.astype(str), entered, t_entry, final, biggest, float(horizon))
