"""`AndesOracle`: stability labels from ANDES time-domain simulation, behind certroa's `Oracle` interface.

The label rule is certroa's own (`certroa.oracle.label_trajectory`, paper eq. oracle) applied to the ANDES
trajectory mapped to the reduced COI state, with the same `OracleSettings` (rho_max, eps_s, T_max) as the
simulation oracle; the early exits are the same two (left the rho_max ball, entered the caller's verified
`safe_region`), checked on ANDES' samples.  One chunk of states is one ANDES run with one copy of the
case per state (`copies`); chunks are independent, so `n_jobs` / `executor` parallelise as for every oracle.

Two models:
* `unit="GENCLS"`: the same swing model as certroa (package docstring), an independent implementation.
* `unit="REGCV1"`: ANDES' voltage-controlled VSG converter with the case's M = 2H and damping, its swing
  equation the same, plus a voltage PI loop, a current loop with PI terms and a converter-voltage lag
  behind a filter reactance `xs`.  Inner-loop states start at their equilibrium for the given angles and
  speeds (`simulate` module).  `REGCV1_TUNING` gives the inner-loop gains used unless `converter=` says
  otherwise: ANDES' own defaults (voltage PI 0.5 + 0.02/s, current PI 0.2 + 0.01/s, Tc = 10 ms) leave Case
  I's SEP linearly unstable (an eigenvalue at +0.69 1/s in certroa time).  With the tuning every paper case
  is small-signal stable and its swing modes sit within 0.035 1/s of certroa's (the user case's are
  damped at 0.036 instead of 0.05 1/s) (`benchmarks/results/andes.md`).

A `safe_region` (a verified set) is proven on the reduced model only.  For GENCLS (the same model) the early
exit on entering it is as sound as in `SimulationOracle`; for REGCV1 it is not, so by default
(`use_safe_region=None`) the REGCV1 oracle ignores the region and runs every trajectory to T_max or out of the
rho_max ball (`expand` always passes its core; the labels then stay T_max labels of the detailed model).
"""

from __future__ import annotations

import numpy as np

from certroa.interop.andes.simulate import AndesSimulator
from certroa.oracle.base import Oracle
from certroa.oracle.function import label_trajectory
from certroa.oracle.inherit import inherited_from_path
from certroa.oracle.result import OracleResult
from certroa.settings.oracle import OracleSettings

#: REGCV1 inner-loop gains of certroa's detailed-model build (ANDES names; the REGCV1 defaults otherwise:
#: xs = 0.2 p.u., ra = 0).  Voltage PI: Kpv = 20 p.u. current per p.u. voltage, Kiv = 50 /s; current PI
#: Kp = 1, Ki = 10 /s; converter-voltage lag Tc = 2 ms.  From an eigenvalue scan (`python
#: benchmarks/andes_crosscheck.py tuning`): weaker voltage gains leave Case I unstable or its swing modes
#: shifted by > 0.2 1/s; with ANDES' default current PI (0.2 + 0.01/s) an integrator mode decays at 0.0013 1/s,
#: far slower than the swing modes (0.05 1/s), so T_max labels would be set by it; this tuning has no mode
#: slower than 0.036 1/s on the paper cases and the user case.
REGCV1_TUNING = {"Kpvd": 20.0, "Kpvq": 20.0, "Kivd": 50.0, "Kivq": 50.0,
                 "KpId": 1.0, "KpIq": 1.0, "KiId": 10.0, "KiIq": 10.0, "Tc": 0.002}


class AndesOracle(Oracle):
    """Labels by ANDES simulation (module docstring).

    Args:
        system: a certroa network or SMIB `System`.
        settings: label thresholds and horizon (default: the case's `[oracle]` table, else the paper preset,
            `t_max` by the decay-rate rule, as `SimulationOracle`).
        unit: "GENCLS" or "REGCV1".
        copies: states per ANDES run (the chunk size).
        h: fixed trapezoidal step in certroa seconds.
        tol: ANDES Newton tolerance.
        fn: rated frequency (Hz) of the mapping.
        converter: REGCV1 parameters (default `REGCV1_TUNING`).
        use_safe_region: exit early on entering the caller's `safe_region`; None: only for GENCLS (docstring).
        executor, n_jobs: see `Oracle`.
    """

    def __init__(self, system, settings: OracleSettings | None = None, unit: str = "GENCLS", copies: int = 64,
                 h: float = 0.02, tol: float = 1e-9, fn: float = 60.0, converter: dict | None = None,
                 use_safe_region: bool | None = None, executor=None, n_jobs: int = 1):
        super().__init__(system.n, executor=executor, n_jobs=n_jobs, chunk_size=copies)
        self.settings = (OracleSettings.from_system(system) if settings is None else settings.resolved(system))
        if unit == "REGCV1" and converter is None:
            converter = REGCV1_TUNING
        self.use_safe_region = (unit == "GENCLS") if use_safe_region is None else bool(use_safe_region)
        self.system_name = system.name
        self.sim = AndesSimulator(system, copies=copies, unit=unit, h=h, tol=tol, fn=fn, converter=converter)

    def settings_dict(self) -> dict:
        return {**self.settings.to_dict(), "oracle": "andes", **self.sim.settings_dict(), "system": self.system_name,
                "use_safe_region": self.use_safe_region}

    def trajectories(self, X, t_end: float | None = None, algebraic: tuple[str, ...] = ()):
        """ANDES trajectories from the rows of `X (m, n)` over `[0, t_end]` (default T_max) in certroa
        coordinates: `t (k,)`, `X (m, k, n)`, `{name: (m, k, N)}` (see `AndesSimulator.simulate`); batches of
        `copies`, joined on the common time grid of the first batch (every batch uses the same fixed step)."""
        X = np.atleast_2d(np.asarray(X, float))
        T = float(self.settings.t_max if t_end is None else t_end)
        parts = [self.sim.simulate(X[i:i + self.chunk_size], T, algebraic=algebraic)
                 for i in range(0, len(X), self.chunk_size)]
        t = parts[0][0]

        def on_grid(tp, A):  # (m, k', c) on tp -> (m, k, c) on t; ANDES shrinks a step when Newton is slow
            if tp.shape == t.shape and np.array_equal(tp, t):
                return A
            return np.stack([np.column_stack([np.interp(t, tp, a[:, j]) for j in range(a.shape[1])]) for a in A])

        alg = {a: np.concatenate([on_grid(p[0], p[2][a]) for p in parts]) for a in algebraic}
        return t, np.concatenate([on_grid(p[0], p[1]) for p in parts]), alg

    def _label_chunk(self, X: np.ndarray, safe_region, n_traj: int, n_traj_unstable: int = 0) -> OracleResult:
        s = self.settings
        if not self.use_safe_region:
            safe_region = None

        def decided(traj):
            if np.any(~(np.linalg.norm(traj, axis=1) < s.rho_max)):
                return True
            return safe_region is not None and bool(safe_region.contains(traj).any())

        t, trajs, _ = self.sim.simulate(X, float(s.t_max), stop=decided)
        m = X.shape[0]
        labels, t_dec = np.zeros(m, np.int8), np.zeros(m)
        reasons = np.full(m, "", dtype="<U17")
        inh, frm, tim = [], [], []
        for r in range(m):
            lab, why, td, k = label_trajectory(t, trajs[r], s, safe_region)
            labels[r], reasons[r], t_dec[r] = lab, why, td
            got = inherited_from_path(X[r], t, trajs[r], lab, why, k, n_traj, n_traj_unstable)
            if got is not None:
                inh.append(got[0])
                tim.append(got[1])
                frm.append(np.full(len(got[1]), r, np.int64))
        inherited = np.concatenate(inh) if inh else np.zeros((0, self.n))
        inherited_from = np.concatenate(frm) if frm else np.zeros(0, np.int64)
        inherited_t = np.concatenate(tim) if tim else np.zeros(0)
        return OracleResult(labels, reasons, t_dec, inherited, inherited_from, m, self.settings_dict(),
                            {"andes_steps": int(len(t) - 1)}, inherited_t)
