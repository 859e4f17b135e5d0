"""Float probes that steer the subdivision (never a proof): does the trajectory of a point reach K within t_max?

A box that contains a point whose trajectory does not reach K within `t_max` can never be proven by the flow
certificate with these settings, so such cells are not integrated; a failed cell is split only if one of its
children's centres is a reaching point.  Classical RK4 with a fixed step (`PROBE_STEP`), vectorised over points;
the probe only decides where work is spent, so its accuracy affects coverage, never soundness.
"""

from __future__ import annotations

import numpy as np

PROBE_STEP = 0.05


def reaches(system, K, X: np.ndarray, t_max: float, domain: float, h: float = PROBE_STEP) -> np.ndarray:
    """`(m,)` bool: the RK4 trajectory of each point `(m, n)` enters K (`K.contains`) before `t_max` without
    leaving `[-domain, domain]^n`."""
    X = np.array(X, dtype=float)
    m = X.shape[0]
    out = np.zeros(m, bool)
    if m == 0:
        return out
    act = np.arange(m)
    x = X.copy()
    t = 0.0
    while act.size and t <= t_max:
        inside = K.contains(x)
        out[act[inside]] = True
        keep = ~inside & np.all(np.abs(x) <= domain, axis=1) & np.all(np.isfinite(x), axis=1)
        act, x = act[keep], x[keep]
        if act.size == 0:
            break
        k1 = system.f(x)
        k2 = system.f(x + 0.5 * h * k1)
        k3 = system.f(x + 0.5 * h * k2)
        k4 = system.f(x + h * k3)
        with np.errstate(over="ignore", invalid="ignore"):
            x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    return out
