"""`SimulationOracle`: labels by batched time-domain simulation of the system's own ODE (paper eq. oracle)."""

from __future__ import annotations

import numpy as np

from certroa.oracle.base import Oracle
from certroa.oracle.field import BatchField
from certroa.oracle.integrator import integrate
from certroa.oracle.result import OracleResult
from certroa.settings import OracleSettings
from certroa.threads import single_threaded


class SimulationOracle(Oracle):
    """Batched Dormand-Prince simulation of `x' = f(x)` (see `certroa.oracle.integrator`).

    Args:
        system: the `System`; its `[oracle]` case-file table, if any, gives default settings.
        settings: `OracleSettings` (None: the case table, else the paper preset); `t_max` None is resolved
            by the decay-rate rule of `certroa.settings.oracle`.
        executor, n_jobs, chunk_size: see `Oracle`.  Each step has a fixed cost (one traced-graph call and
            the numpy bookkeeping), so big chunks pay.  Measured CPU time, Case II slice states: 8192 states
            in chunks of 512 / 2048 / 8192 take 6.7 / 2.5 / 1.5 s; 32768 states in 8192 / 32768 take 6.0 / 6.8 s.

    Example::

        oracle = SimulationOracle(load_case("case2"))
        res = oracle.label(X, safe_region=sep_neighbourhood(system), n_traj=10)
    """

    def __init__(self, system, settings: OracleSettings | None = None, executor=None, n_jobs: int = 1,
                 chunk_size: int = 8192):
        super().__init__(system.n, executor=executor, n_jobs=n_jobs, chunk_size=chunk_size)
        self.system_name = system.name
        self._system = system  # the safe region's record must be for it (`Oracle.proof_system`); not pickled
        if settings is None:
            self.settings = OracleSettings.from_system(system)
        else:
            self.settings = settings.resolved(system)
        self.field = BatchField(system, backend=self.settings.backend)

    def settings_dict(self) -> dict:
        return {**self.settings.to_dict(), "oracle": "simulation", "method": "dopri5 per-trajectory steps",
                "system": self.system_name}

    def _label_chunk(self, X: np.ndarray, safe_region, n_traj: int) -> OracleResult:
        with single_threaded():  # many small batches; the caller's torch thread count is restored after
            return integrate(self.field, X, self.settings, safe_region=safe_region, n_traj=n_traj)
