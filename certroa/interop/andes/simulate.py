"""`AndesSimulator`: ANDES time-domain runs from certroa initial states, returned in certroa's coordinates.

How an initial state is set.  The ANDES system is built once (`build.build_system`: power flow at the SEP,
`TDS.init()`, setpoints overwritten, snapshot).  Per batch, `TDS.reinit()` restores that snapshot; then the
swing states of every unit are overwritten with the requested angles and speed deviations (`delta`, and
`omega` for GENCLS or `dw` for REGCV1, from `mapping.machine_states`), and every other variable is put at the
equilibrium of the fast subsystem for those swing states: Newton's method on

    f_fast(x_swing, x_fast, y) = 0,   g(x_swing, x_fast, y) = 0      for (x_fast, y),  x_swing held,

with ANDES' own residuals and Jacobians (f = T x', so f = 0 is x' = 0 for every fast state).  For GENCLS there
are no fast states: this is the consistent solution of the network equations.  For REGCV1 it places the
PI-controller integrators and the converter-voltage lags where the inner loops are at rest: bus voltage
`vd = vref`, `vq = 0` in the unit's frame, currents equal to their references, i.e. exactly the reduced
model's stiff voltage source at that angle.  Then TDS runs with ANDES' implicit trapezoidal rule at a fixed
step, in segments, so the run stops once every trajectory is decided (`stop`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from certroa.errors import ConfigError, OracleError
from certroa.interop.andes.build import build_system, quiet
from certroa.interop.andes.mapping import SwingScale, grid_data, machine_states, reduced_states

_SPEED = {"GENCLS": "omega", "REGCV1": "dw"}
_SPEED_OFFSET = {"GENCLS": 1.0, "REGCV1": 0.0}


def _scipy(A) -> sp.csc_matrix:
    return sp.csc_matrix((np.asarray(A.V).ravel(), (np.asarray(A.I).ravel(), np.asarray(A.J).ravel())),
                         shape=A.size)


class AndesSimulator:
    """Simulate a certroa case in ANDES, `copies` trajectories per time-domain run.

    Args:
        system: a certroa network or SMIB `System`.
        copies: trajectories per ANDES run (the batch; shorter batches are padded with the SEP).
        unit: "GENCLS" (the same swing model) or "REGCV1" (VSG with voltage and current PI loops).
        h: fixed step of the trapezoidal rule in certroa seconds (ANDES gets `h / kappa`).
        tol: Newton tolerance on the per-step increments (ANDES `TDS.config.tol`; its default 1e-4 is loose).
        fn: rated frequency of the ANDES devices (Hz), sets `kappa = sqrt(2 pi fn)`.
        segment: simulated certroa seconds between two `stop` checks.
        converter: REGCV1 parameter overrides (see `build.build_system`).
        honest: Newton with a fresh Jacobian every iteration (ANDES `honest`); None: for REGCV1 only.  ANDES'
            lazy Jacobian needs 7 iterations per REGCV1 step, and at 7 ANDES shrinks the step (to 0.95 h, then
            regrows it): measured 3.2x the steps and 2.5x the CPU time of the honest runs, which keep h fixed;
            for GENCLS the lazy Jacobian converges in under 7 and is 1.6x cheaper.
    """

    def __init__(self, system, copies: int = 32, unit: str = "GENCLS", h: float = 0.02, tol: float = 1e-9,
                 fn: float = 60.0, segment: float = 5.0, converter: dict | None = None, honest: bool | None = None):
        if not (isinstance(copies, int) and copies >= 1):
            raise ConfigError(f"copies must be a positive integer, got {copies!r}")
        if not (h > 0 and tol > 0 and segment > 0 and fn > 0):
            raise ConfigError(f"need h, tol, segment, fn > 0; got h={h}, tol={tol}, segment={segment}, fn={fn}")
        self.n, self.copies, self.unit = system.n, copies, unit  # no System kept: it does not pickle
        self.h, self.tol, self.segment = float(h), float(tol), float(segment)
        self.scale = SwingScale(fn)
        self.grid = grid_data(system)
        self.converter = dict(converter or {})
        self.honest = (unit == "REGCV1") if honest is None else bool(honest)
        self._ss = None

    def settings_dict(self) -> dict:
        return {"simulator": "andes", "unit": self.unit, "h": self.h, "tol": self.tol, "fn": self.scale.fn,
                "copies": self.copies, "converter": self.converter, "method": "trapezoid, fixed step",
                "honest_newton": self.honest}

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_ss"] = None  # an ANDES System is rebuilt in each worker
        return state

    @property
    def ss(self):
        """The ANDES `System` (built on first use)."""
        if self._ss is None:
            self._ss = build_system(self.grid, self.copies, self.unit, self.scale, self.converter)
            tds = self._ss.TDS
            tds.config.tol = self.tol
            tds.config.tstep = self.h / self.scale.kappa
            tds.config.fixt, tds.config.shrinkt = 1, 1
            tds.config.honest = int(self.honest)
        return self._ss

    def eigenvalues(self, x=None) -> np.ndarray:
        """Eigenvalues (1/s of certroa time) of ANDES' state matrix `A = T^-1 (f_x - f_y g_y^-1 g_x)` at the
        reduced state `x` (default the SEP) of copy 0, every ANDES state included: for a network the common
        angle (0) and the common speed (`-D/M`) on top of certroa's `2(N-1)` modes; for REGCV1 the inner loops."""
        ss = self.ss
        X = np.zeros((self.copies, self.n))
        if x is not None:
            X[0] = x
        with quiet():
            self._set_initial(ss, X)
            ss.j_update(models=ss.exist.pflow_tds)
        d = ss.dae
        fx, fy, gx, gy = (_scipy(A).toarray() for A in (d.fx, d.fy, d.gx, d.gy))
        A = (fx - fy @ np.linalg.solve(gy, gx)) / np.asarray(d.Tf, float).ravel()[:, None]
        dyn = getattr(ss, self.unit)  # the copies are decoupled: keep copy 0's states (its first N devices)
        mine = np.sort(np.concatenate([np.asarray(getattr(dyn, st).a[:self.grid.N]) for st in dyn.states]))
        return np.linalg.eigvals(A[np.ix_(mine, mine)]) / self.scale.kappa

    # -- one batch ---------------------------------------------------------------------------------
    def simulate(self, X0, t_end: float, stop=None, algebraic: tuple[str, ...] = ()):
        """Trajectories from the rows of `X0` (`(m, n)`, m <= copies) up to `t_end` certroa seconds.

        Args:
            stop: optional `stop(X) -> bool` on one trajectory so far (`(k, n)`); the run ends early once every
                trajectory is stopped (checked every `segment` seconds).
            algebraic: names of unit algebraic variables (e.g. "Id", "Iq") to return as well.

        Returns:
            `t (k,)` certroa seconds from 0, `X (m, k, n)` reduced states (row 0 is the initial state after the
            fast-subsystem solve, i.e. `X0` up to round-off), and a dict `name -> (m, k, N)` of `algebraic`.
        """
        X0 = np.atleast_2d(np.asarray(X0, float))
        m = X0.shape[0]
        if m > self.copies:
            raise ConfigError(f"{m} states for a batch of {self.copies} copies")
        if not t_end > 0:
            raise ConfigError(f"t_end must be positive, got {t_end}")
        pad = np.zeros((self.copies, self.n))
        pad[:m] = X0
        ss, k = self.ss, self.scale.kappa
        with quiet():
            self._set_initial(ss, pad)
            decided = np.zeros(m, bool)
            T = 0.0
            while T < t_end * (1 - 1e-12):
                T = min(T + self.segment, t_end)
                ss.TDS.config.tf = T / k
                ok = ss.TDS.run(no_summary=True)
                t, X, alg = self._collect(ss, m, algebraic)
                if not ok:
                    raise OracleError(f"ANDES time-domain simulation ({self.unit}) failed at t = "
                                      f"{float(ss.dae.t) * k:.4g} certroa s: {ss.TDS.err_msg or 'no convergence'}")
                if stop is not None:
                    decided |= np.array([stop(X[r]) for r in range(m)])
                    if decided.all():
                        break
        return t, X, alg

    def _set_initial(self, ss, X):
        dyn = getattr(ss, self.unit)
        delta, dw = machine_states(self.grid, self.scale, X)
        ss.TDS.reinit()
        dae = ss.dae
        dae.x[dyn.delta.a] = delta.ravel()
        dae.x[getattr(dyn, _SPEED[self.unit]).a] = dw.ravel() + _SPEED_OFFSET[self.unit]
        self._fast_equilibrium(ss, np.concatenate([dyn.delta.a, getattr(dyn, _SPEED[self.unit]).a]))
        self._x0 = np.array(dae.x), np.array(dae.y)

    def _fast_equilibrium(self, ss, swing, tol: float = 1e-11, max_iter: int = 30):
        """Newton on (f_fast, g) = 0 for (x_fast, y) with the swing states fixed (module docstring)."""
        dae, tds = ss.dae, ss.TDS
        fast = np.setdiff1d(np.arange(dae.n), swing)
        for _ in range(max_iter):
            ss.vars_to_models()
            tds.fg_update(ss.exist.pflow_tds)
            r = np.concatenate([np.asarray(dae.f).ravel()[fast], np.asarray(dae.g).ravel()])
            if np.max(np.abs(r)) < tol:
                return
            ss.j_update(models=ss.exist.pflow_tds)
            fx, fy, gx, gy = (_scipy(A) for A in (dae.fx, dae.fy, dae.gx, dae.gy))
            J = sp.bmat([[fx[fast][:, fast], fy[fast]], [gx[:, fast], gy]], format="csc")
            dz = splu(J).solve(r)
            dae.x[fast] -= dz[:fast.size]
            dae.y[:] -= dz[fast.size:]
        raise OracleError(f"ANDES ({self.unit}): no fast-subsystem equilibrium at the given angles and speeds "
                          f"(residual {np.max(np.abs(r)):.3g} after {max_iter} Newton steps)")

    def _collect(self, ss, m, algebraic):
        """Samples so far, with the initial state prepended (ANDES stores steps after t = 0 only)."""
        dyn = getattr(ss, self.unit)
        ts = ss.dae.ts
        x0, y0 = self._x0
        xs = np.vstack([x0[None], np.asarray(ts.x).reshape(-1, x0.size)])
        t = np.concatenate([[0.0], np.asarray(ts.t, float)]) * self.scale.kappa
        # ANDES ends a segment with a round-off step (~1e-15 s) when t lands just short of tf: drop those samples
        keep = np.concatenate([[True], np.diff(t) > 1e-6 * self.h])
        t, xs = t[keep], xs[keep]
        N = self.grid.N
        delta = xs[:, dyn.delta.a].reshape(len(t), self.copies, N)[:, :m]
        dw = xs[:, getattr(dyn, _SPEED[self.unit]).a].reshape(len(t), self.copies, N)[:, :m]
        dw = dw - _SPEED_OFFSET[self.unit]
        X = np.stack([reduced_states(self.grid, self.scale, delta[:, r], dw[:, r]) for r in range(m)])
        alg = {}
        if algebraic:
            ys = np.vstack([y0[None], np.asarray(ts.y).reshape(-1, y0.size)])[keep]
            for name in algebraic:
                alg[name] = ys[:, getattr(dyn, name).a].reshape(len(t), self.copies, N)[:, :m].transpose(1, 0, 2)
        return t, X, alg
