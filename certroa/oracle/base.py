"""`Oracle`: the one interface every labeller implements (simulation, external EMT tool, lab bench).

A subclass implements `_label_chunk(X, safe_region, n_traj, n_traj_unstable=0) -> OracleResult` for an `(c, n)` chunk of
initial states.  `label` validates the input once, cuts it into chunks of `chunk_size` rows, runs them
serially, on a local process pool (`n_jobs`) or on any `concurrent.futures.Executor` (e.g. Dask), and
joins the results in chunk order.  A subclass whose chunks are independent per state (every certroa oracle)
therefore gives the same labels for any chunking, worker count or completion order.
"""

from __future__ import annotations

import weakref
from abc import ABC, abstractmethod

import numpy as np

from certroa.errors import ConfigError, VerificationError
from certroa.executors import pieces, shared_value, sharing
from certroa.oracle.executors import map_ordered, process_pool, resolve_n_jobs
from certroa.oracle.result import OracleResult
from certroa.regions.trust import require_verified


def _run_chunk(oracle: "Oracle", X: np.ndarray, safe_region, n_traj: int, n_traj_unstable: int = 0) -> OracleResult:
    if n_traj_unstable:
        return oracle._label_chunk(X, safe_region, n_traj, n_traj_unstable)
    return oracle._label_chunk(X, safe_region, n_traj)  # a subclass written before n_traj_unstable existed


def _run_shared_chunk(key: str, payload, X: np.ndarray, n_traj: int, n_traj_unstable: int = 0) -> OracleResult:
    oracle, safe_region = shared_value(key, payload)
    return _run_chunk(oracle, X, safe_region, n_traj, n_traj_unstable)


class Oracle(ABC):
    """Labels initial states stable (1) or unstable (0) (paper eq. oracle).

    Args:
        n: state dimension.
        executor: any `concurrent.futures.Executor` (a Dask client's `get_executor()` included);
            overrides `n_jobs`.
        n_jobs: local worker processes when no executor is given (1: serial, -1: all cores); with an executor,
            the number of its workers to keep busy (each call cut into at least `n_jobs` chunks, no local pool).
        chunk_size: most initial states per unit of work (with `n_jobs` > 1, smaller so that every worker
            gets a chunk).
    """

    def __init__(self, n: int, executor=None, n_jobs: int = 1, chunk_size: int = 2048):
        if not isinstance(chunk_size, int) or chunk_size < 1:
            raise ConfigError(f"chunk_size must be a positive integer, got {chunk_size!r}")
        self.n, self.executor, self.chunk_size = int(n), executor, chunk_size
        self.n_jobs = resolve_n_jobs(n_jobs)
        self._pool = None

    # -- subclass hooks -------------------------------------------------------------------------
    @abstractmethod
    def _label_chunk(self, X: np.ndarray, safe_region, n_traj: int, n_traj_unstable: int = 0) -> OracleResult:
        """Labels of an `(c, n)` float64 chunk; `inherited_from` indexes rows of this chunk.  A subclass that hands
        back no points of unstable trajectories may omit `n_traj_unstable` (it is only passed when > 0)."""

    def settings_dict(self) -> dict:
        """JSON-able settings written into every result."""
        return {}

    def proof_system(self):
        """The System a `safe_region`'s proof record must be for (None: only the record's integrity is checked,
        e.g. an external simulator without a System)."""
        return getattr(self, "_system", None)

    # -- public call ----------------------------------------------------------------------------
    def label(self, X, *, safe_region=None, n_traj: int = 0, n_traj_unstable: int = 0,
              progress: bool = False) -> OracleResult:
        """Label the rows of `X`.

        Args:
            X: `(m, n)` float64 SEP-shifted initial states (a single `(n,)` state is accepted).
            safe_region: a proven subset of the ROA (`certroa.regions.trust.require_verified` for the oracle's
                system, e.g. a verified certificate sublevel set); a trajectory entering it is stable (early
                exit).  For a forward-invariant set inside the eps_s ball (`sep_neighbourhood` in the paper
                cases) this is exactly the T_max label; for a larger verified set it is the infinite-horizon
                verdict, which differs from the T_max label only for a trajectory that enters so late that it is
                not yet within eps_s at T_max.
            n_traj: states returned per stable trajectory (eq. inherit); they are not queries.
            n_traj_unstable: states returned per unstable trajectory (unstable like their initial state,
                `certroa.oracle.inherit`); they are not queries either.
            progress: progress bar over chunks on a terminal.

        Returns:
            `OracleResult` with `queries = m`.
        """
        X = np.asarray(X, dtype=np.float64)
        if X.ndim == 1 and X.shape[0] == self.n:
            X = X[None, :]
        if X.ndim != 2 or X.shape[1] != self.n:
            raise ConfigError(f"initial states must be an (m, {self.n}) array, got shape {X.shape}")
        if not np.all(np.isfinite(X)):
            raise ConfigError("initial states contain NaN or inf")
        for name, k in (("n_traj", n_traj), ("n_traj_unstable", n_traj_unstable)):
            if not isinstance(k, (int, np.integer)) or isinstance(k, bool) or k < 0:
                raise ConfigError(f"{name} must be a non-negative integer, got {k!r}")
        if safe_region is not None:
            if getattr(safe_region, "n", self.n) != self.n:
                raise ConfigError(f"safe_region lives in R^{safe_region.n}, the oracle in R^{self.n}")
            try:
                require_verified(safe_region, self.proof_system(), role="safe_region")
            except VerificationError as exc:
                raise ConfigError(f"{exc}. Pass None to run to T_max") from None
        # At most chunk_size rows a chunk, enough chunks to keep every worker busy, in a multiple of the workers and
        # of even sizes (a chunk has a fixed cost, so an odd last chunk would leave the other workers idle);
        # chunking never changes a result.
        cuts = pieces(X.shape[0], self.n_jobs, self.chunk_size)
        executor = self._executor(len(cuts))
        # the oracle and the safe region travel once per worker process, not once per chunk (executors.sharing)
        with sharing(executor) as share:
            ref = share((self, safe_region))
            chunks = [(*ref, X[a:b], int(n_traj), int(n_traj_unstable)) for a, b in cuts]
            parts = map_ordered(_run_shared_chunk, chunks, executor, progress=progress,
                                weights=[b - a for a, b in cuts])
        return OracleResult.concatenate(parts, self.n, self.settings_dict())

    # -- executors ------------------------------------------------------------------------------
    def _executor(self, n_chunks: int):
        if self.executor is not None:
            return self.executor
        if self.n_jobs == 1 or n_chunks <= 1:
            return None
        if self._pool is None:
            self._pool = process_pool(self.n_jobs)
            weakref.finalize(self, self._pool.shutdown, wait=False, cancel_futures=True)
        return self._pool

    def close(self) -> None:
        """Shut down the local process pool, if one was started (a caller's executor is left alone)."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __getstate__(self):
        state = dict(self.__dict__)
        state["executor"], state["_pool"] = None, None  # workers label their chunk serially
        state.pop("_system", None)  # trust is decided in the parent; a System does not pickle
        return state
