"""Independent per-point reference labeller: scipy `solve_ivp` with a terminal divergence event.

It shares nothing with certroa's integrator: the vector field is the System's CasADi graph evaluated by
CasADi's own `Function` (not certroa's tape), and only the label rule of paper eq. oracle is common.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp


def _rhs(system):
    F = ca.Function("f", [system.x_sym], [system.f_expr])
    return lambda t, x: np.asarray(F(x)).ravel()


def reference_labels(system, X, settings, method="DOP853", rtol=1e-10, atol=1e-12, dense: bool = False) -> np.ndarray:
    """`(m,)` int8 labels of paper eq. oracle with `settings` (rho_max, eps_s, t_max).

    The divergence event is found by a sign change of `||x|| - rho_max` between step ends, so an excursion past
    rho_max shorter than one step is missed (DOP853 takes long steps on smooth fields); `dense` also reads
    `sup ||x(t)||` off the dense output on 20001 times (tests/oracle/test_excursion.py)."""
    rhs = _rhs(system)

    def out(t, x):
        return np.linalg.norm(x) - settings.rho_max

    out.terminal, out.direction = True, 1
    labels = np.zeros(len(X), np.int8)
    for k, x0 in enumerate(np.asarray(X, float)):
        sol = solve_ivp(rhs, (0.0, settings.t_max), x0, method=method, rtol=rtol, atol=atol, events=out,
                        dense_output=dense)
        if dense and sol.status == 0:
            if np.linalg.norm(sol.sol(np.linspace(0.0, settings.t_max, 20001)), axis=0).max() >= settings.rho_max:
                continue
        if sol.status == 0 and np.linalg.norm(sol.y[:, -1]) < settings.eps_s:
            labels[k] = 1
    return labels


def threshold_margin(system, x0, settings, rtol=1e-10, atol=1e-12) -> float:
    """Relative closeness of the trajectory from `x0` to a label threshold:
    `min(|sup_t ||x(t)|| / rho_max - 1|, | ||x(T_max)|| / eps_s - 1 |)` on a fine dense-output grid."""
    sol = solve_ivp(_rhs(system), (0.0, settings.t_max), np.asarray(x0, float), method="DOP853", rtol=rtol,
                    atol=atol, dense_output=True)
    nrm = np.linalg.norm(sol.sol(np.linspace(0, settings.t_max, 20001)), axis=0)
    return float(min(abs(nrm.max() / settings.rho_max - 1), abs(nrm[-1] / settings.eps_s - 1)))
