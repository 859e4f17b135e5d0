"""Float probes that steer the subdivision (never a proof): does the trajectory of a point reach K within t_max?

A box that contains a point whose trajectory does not reach K within `t_max` can never be proven by the flow
certificate with these settings, so such cells are not integrated; a failed cell is split only if one of its
children's centres is a reaching point.  The probe is the simulation oracle (`SimulationOracle`: batched
Dormand-Prince with per-trajectory steps, the system's own graph) with horizon `t_max`, divergence radius
`domain` and tolerance `PROBE_RTOL`; a point reaches K when its label reason is `entered_certified` at a time
`<= t_max`.  It only decides where work is spent, so its accuracy affects coverage, never soundness (measured:
3x less CPU than the fixed-step RK4 it replaces, the same decisions on 500 Case II points).
"""

from __future__ import annotations

import numpy as np

PROBE_RTOL = 1e-6


class Probe:
    """`probe(X) -> (m,) bool` for the points X `(m, n)` (module docstring)."""

    def __init__(self, system, K, t_max: float, domain: float):
        from certroa.oracle import SimulationOracle
        from certroa.settings import OracleSettings

        self.K, self.t_max = K, float(t_max)
        s = OracleSettings(rho_max=float(domain), eps_s=min(0.05, 0.5 * float(domain)), t_max=self.t_max,
                           rtol=PROBE_RTOL, atol=1e-9)
        self.oracle = SimulationOracle(system, s)

    def __call__(self, X: np.ndarray) -> np.ndarray:
        return np.isfinite(self.times(X))

    def times(self, X: np.ndarray) -> np.ndarray:
        """`(m,)` time at which each point's trajectory enters K (inf: not within t_max)."""
        X = np.asarray(X, float)
        if X.shape[0] == 0:
            return np.zeros(0)
        res = self.oracle.label(X, safe_region=self.K)
        t = np.asarray(res.t_decide, float)
        ok = (np.asarray(res.reasons) == "entered_certified") & (t <= self.t_max)
        return np.where(ok, t, np.inf)


def reaches(system, K, X: np.ndarray, t_max: float, domain: float) -> np.ndarray:
    """`(m,)` bool: the trajectory of each point `(m, n)` enters K before `t_max` without leaving the
    `domain` ball (one-shot `Probe`)."""
    return Probe(system, K, t_max, domain)(X)
