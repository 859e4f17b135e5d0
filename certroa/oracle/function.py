"""`FunctionOracle`: put any simulator (a plain Python function, an EMT tool, a lab bench) behind `Oracle.label`.

The wrapped function takes one initial state `x0` `(n,)` and returns either

* a sampled trajectory `(t, X)`, `t` `(k,)` increasing from 0, `X` `(k, n)`; certroa then applies the same
  label rule as the simulation oracle (`label_trajectory`), so the verdict, its reason and the inherited
  points mean the same for every oracle; or
* a bare label (bool or 0/1), recorded with reason `external` (no inherited points).

The function stops where it likes (e.g. at divergence), but a trajectory that neither left the rho_max ball
nor entered the safe region must reach `T_max`; one that stops earlier with its last state on the rho_max
sphere (within a relative `1e-6`, an ODE solver's event location) counts as diverged there.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from certroa.errors import ConfigError, OracleError
from certroa.oracle.base import Oracle
from certroa.oracle.inherit import inherited_from_path
from certroa.oracle.result import OracleResult
from certroa.settings import OracleSettings

_EVENT_RTOL = 1e-6


def label_trajectory(t, X, s: OracleSettings, safe_region=None) -> tuple[int, str, float, int]:
    """Paper eq. oracle on a sampled trajectory.

    Returns:
        `(label, reason, t_decide, k)`: `k` is the index of the deciding sample.
    """
    t, X = np.asarray(t, np.float64), np.asarray(X, np.float64)
    if t.ndim != 1 or X.ndim != 2 or X.shape[0] != t.size or t.size == 0 or np.any(np.diff(t) < 0):
        raise OracleError(f"a trajectory must be t (k,) non-decreasing and X (k, n); got {t.shape}, {X.shape}")
    T = float(s.t_max)
    upto = np.flatnonzero(t <= T * (1 + 1e-12))
    t, X = t[upto], X[upto]
    nrm = np.linalg.norm(X, axis=1)
    out = np.flatnonzero(~(nrm < s.rho_max))  # NaN counts as diverged
    first_out = out[0] if out.size else t.size
    if safe_region is not None:
        ins = np.flatnonzero(safe_region.contains(X[:first_out]))
        if ins.size:
            return 1, "entered_certified", float(t[ins[0]]), int(ins[0])
    if out.size:
        return 0, "diverged", float(t[first_out]), int(first_out)
    if t[-1] < T * (1 - 1e-9):
        if nrm[-1] >= s.rho_max * (1 - _EVENT_RTOL):  # stopped by its own terminal event on the sphere
            return 0, "diverged", float(t[-1]), t.size - 1
        raise OracleError(f"the external simulator stopped at t = {t[-1]:.6g} s inside the rho_max ball, before "
                          f"T_max = {T:.6g} s; simulate to T_max (or until ||x|| >= rho_max)")
    k = t.size - 1
    return (1, "converged", T, k) if nrm[k] < s.eps_s else (0, "horizon", T, k)


def inherit_points(X, k: int, n_traj: int) -> np.ndarray:
    """Up to `n_traj` states of a stable sampled trajectory `X (K, n)`, evenly spread over samples `1..k` (the
    initial state, a query, is never inherited; eq. inherit)."""
    Xs = np.asarray(X, np.float64)[1:k + 1]
    pick = np.unique(np.round(np.linspace(0, len(Xs) - 1, min(n_traj, len(Xs)))).astype(int))
    return Xs[pick]


class FunctionOracle(Oracle):
    """Oracle backed by `fn(x0) -> (t, X)` or `fn(x0) -> label`.

    Args:
        fn: the simulator, called once per initial state (picklable when run on processes or Dask).
        n: state dimension.
        settings: label thresholds; `t_max` must be concrete unless `system` is given to resolve it.
        system: optional System, to resolve `t_max` by the decay-rate rule and to check that a `safe_region`'s
            proof record was made for it (without one only the record's integrity is checked).
        executor, n_jobs, chunk_size: see `Oracle` (external tools usually want chunk_size 1).
    """

    def __init__(self, fn: Callable, n: int, settings: OracleSettings | None = None, system=None,
                 executor=None, n_jobs: int = 1, chunk_size: int = 1):
        super().__init__(n, executor=executor, n_jobs=n_jobs, chunk_size=chunk_size)
        settings = settings or OracleSettings.paper()
        if system is not None:
            settings = settings.resolved(system)
            self._system = system  # a safe region's record must be for it (`Oracle.proof_system`)
        if settings.t_max is None:
            raise ConfigError("FunctionOracle needs a concrete t_max: set OracleSettings(t_max=...) or pass system=")
        self.fn, self.settings = fn, settings

    def settings_dict(self) -> dict:
        return {**self.settings.to_dict(), "oracle": "function", "function": getattr(self.fn, "__name__", "?")}

    def _label_chunk(self, X: np.ndarray, safe_region, n_traj: int, n_traj_unstable: int = 0) -> OracleResult:
        m = X.shape[0]
        labels, t_dec = np.zeros(m, np.int8), np.zeros(m)
        reasons = np.full(m, "", dtype="<U17")
        inh, frm, tim = [], [], []
        for r in range(m):
            out = self.fn(X[r].copy())
            if isinstance(out, tuple) and len(out) == 2:
                lab, why, td, k = label_trajectory(out[0], out[1], self.settings, safe_region)
                got = inherited_from_path(X[r], out[0], out[1], lab, why, k, n_traj, n_traj_unstable)
                if got is not None:
                    inh.append(got[0])
                    tim.append(got[1])
                    frm.append(np.full(len(got[1]), r, np.int64))
            elif isinstance(out, (bool, int, np.integer, np.bool_)) and int(out) in (0, 1):
                lab, why, td = int(out), "external", np.nan
            else:
                raise OracleError(f"{getattr(self.fn, '__name__', 'oracle function')} returned {type(out).__name__}; "
                                  "return (t, X) or a 0/1 label")
            labels[r], reasons[r], t_dec[r] = lab, why, td
        inherited = np.concatenate(inh) if inh else np.zeros((0, self.n))
        inherited_from = np.concatenate(frm) if frm else np.zeros(0, np.int64)
        inherited_t = np.concatenate(tim) if tim else np.zeros(0)
        return OracleResult(labels, reasons, t_dec, inherited, inherited_from, m, self.settings_dict(), {}, inherited_t)
