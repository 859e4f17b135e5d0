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
        ss = self.ss
        with quiet():
            self._set_initial(ss, pad)
            cols = self._columns(ss, algebraic)
            x0, y0 = self._x0
            t, parts = [np.zeros(1)], [np.concatenate([x0[cols["x"]], y0[cols["y"]]])[None]]
            X = [self._reduced(parts[0], m)]
            decided = np.zeros(m, bool)
            T = 0.0
            while T < t_end * (1 - 1e-12):
                T = min(T + self.segment, t_end)
                ss.TDS.config.tf = T / self.scale.kappa
                ok = ss.TDS.run(no_summary=True)
                tk, part = self._take(ss, cols, t[-1][-1])
                ss.dae.ts.reset()  # keep only this run's columns: all of ANDES' y every step is ~1 GB per 100 s
                t.append(tk)
                parts.append(part)
                X.append(self._reduced(part, m))
                if not ok:
                    raise OracleError(f"ANDES time-domain simulation ({self.unit}) failed at t = "
                                      f"{float(ss.dae.t) * self.scale.kappa:.4g} certroa s: "
                                      f"{ss.TDS.err_msg or 'no convergence'}")
                if stop is not None:
                    Xs = np.concatenate(X, axis=1)
                    decided |= np.array([stop(Xs[r]) for r in range(m)])
                    if decided.all():
                        break
        t, X, part = np.concatenate(t), np.concatenate(X, axis=1), np.concatenate(parts)
        N, nx = self.grid.N, cols["x"].size
        alg = {name: part[:, nx + j * self.copies * N: nx + (j + 1) * self.copies * N]
               .reshape(len(t), self.copies, N)[:, :m].transpose(1, 0, 2) for j, name in enumerate(algebraic)}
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

    def _columns(self, ss, algebraic) -> dict:
        """Addresses kept from ANDES' time series: every unit's angle and speed, then the `algebraic` names."""
        dyn = getattr(ss, self.unit)
        x = np.concatenate([np.asarray(dyn.delta.a), np.asarray(getattr(dyn, _SPEED[self.unit]).a)])
        y = np.concatenate([np.asarray(getattr(dyn, name).a) for name in algebraic]) if algebraic else np.zeros(0, int)
        return {"x": x, "y": y.astype(int)}

    def _take(self, ss, cols, t_last: float):
        """This run's samples `(t (k,), columns (k, c))`, dropping the round-off step (~1e-15 s) ANDES takes when
        a segment's last step lands just short of tf."""
        ts = ss.dae.ts
        t = np.asarray(ts.t, float).ravel() * self.scale.kappa
        xs = np.asarray(ts.x).reshape(len(t), -1)[:, cols["x"]]
        ys = np.asarray(ts.y).reshape(len(t), -1)[:, cols["y"]]
        keep = np.diff(np.concatenate([[t_last], t])) > 1e-6 * self.h
        return t[keep], np.hstack([xs, ys])[keep]

    def _reduced(self, part, m):
        """Reduced states `(m, k, n)` of the first `m` copies from kept columns `(k, c)`."""
        N, C = self.grid.N, self.copies
        delta = part[:, :C * N].reshape(-1, C, N)[:, :m]
        dw = part[:, C * N:2 * C * N].reshape(-1, C, N)[:, :m] - _SPEED_OFFSET[self.unit]
        return np.stack([reduced_states(self.grid, self.scale, delta[:, r], dw[:, r]) for r in range(m)])
