"""Put an external simulator behind certroa's oracle interface.

Here the "external tool" is a plain Python function that integrates the single-machine swing equation
with scipy; a real EMT tool or a lab test bench would be wrapped the same way: take an initial state
`x0` (n,), return the sampled trajectory `(t, X)` up to T_max (or until it leaves the rho_max ball).
certroa applies its label rule (paper eq. oracle), returns the same `OracleResult` as the built-in
simulation oracle, subsamples inherited points, and can run the calls on a process pool or Dask.

Run:  python examples/external_oracle.py
"""

import numpy as np
from scipy.integrate import solve_ivp

from certroa.oracle import FunctionOracle, OracleSettings

M, D, PM, PMAX = 2.0, 0.2, 0.5, 1.0  # a single-machine infinite-bus model, SEP-shifted
DELTA_S = np.arcsin(PM / PMAX)


def swing_simulator(x0, t_max=150.0, rho_max=5.0):
    """The 'external tool': one time-domain run from x0 = (angle deviation, frequency deviation)."""

    def rhs(t, x):
        return [x[1], (PM - PMAX * np.sin(x[0] + DELTA_S) - D * x[1]) / M]

    def left_ball(t, x):
        return np.hypot(x[0], x[1]) - rho_max

    left_ball.terminal = True
    sol = solve_ivp(rhs, (0.0, t_max), x0, rtol=1e-8, atol=1e-10, events=left_ball, max_step=0.5)
    return sol.t, sol.y.T


def main() -> None:
    settings = OracleSettings(rho_max=5.0, eps_s=0.05, t_max=150.0)  # the tool's horizon, stated explicitly
    oracle = FunctionOracle(swing_simulator, n=2, settings=settings)
    X = np.array([[0.5, 0.0], [1.5, 0.0], [0.0, 1.2], [-2.0, 0.5]])
    res = oracle.label(X, n_traj=5)
    for x, lab, why, t in zip(X, res.labels, res.reasons, res.t_decide, strict=True):
        print(f"x0 = {x}  ->  {'stable' if lab else 'unstable'} ({why} at t = {t:.1f} s)")
    print(f"queries: {res.queries}, inherited points: {len(res.inherited)} (not queries)")


if __name__ == "__main__":
    main()
