"""`BatchField`: the system's vector field and one Dormand-Prince step on a `(n, m)` batch, picklable.

The field is the system's own CasADi graph (`System.x_sym`, `System.f_expr`) replayed by
`certroa.systems.tape.Tape`, so the oracle integrates exactly the equations every other stage uses.
States are laid out `(n, m)`, one contiguous row per coordinate, because the tape works coordinate-wise.

Backend (measured on this project's 2-core CPU, Case II, n = 4, 108 tape instructions, one thread, per
field evaluation): CasADi `Function.map(m)` (its VM; code generation would need a compiler at run time)
750 ns per state; `System.f` (numpy, strided columns) 190 ns; numpy on contiguous rows 134 ns; eager torch on
rows 46 ns at m = 20 000 but ~300 us of Python dispatch per call; the same torch ops recorded once with
`torch.jit.trace` ~70 us per call at m = 1 and ~35 ns per state at large m.  The default `torch` backend
therefore traces the whole Dormand-Prince step (7 stages and the error norm) into one TorchScript graph:
no compiler, the same ATen kernels as eager torch (no fusion on CPU), and one call per step.  Every operation
is elementwise over the batch, so a state's step never depends on which other states share its batch.
"""

from __future__ import annotations

import warnings

import casadi as ca
import numpy as np

from certroa.oracle.dopri import dopri_step
from certroa.systems.tape import Tape, numpy_ops

_WORKER_CACHE: dict = {}


class BatchField:
    """`f` and a DOPRI5 step on `(n, m)` float64 arrays.

    Args:
        system: the System (only its CasADi graph is kept).
        backend: `torch` (traced step) or `numpy`.
    """

    def __init__(self, system, backend: str = "torch"):
        self.n = int(system.n)
        self.backend = backend
        # A serialised CasADi Function pickles where SX objects do not.
        self._blob = ca.Function("oracle_f", [system.x_sym], [system.f_expr]).serialize()
        self._build()

    def _build(self) -> None:
        fun = ca.Function.deserialize(self._blob)
        x = ca.SX.sym("x", self.n)
        self._tape = Tape(x, fun(x))
        self._traced = None
        if self.backend == "torch":
            import torch

            # no torch.set_num_threads here: the oracle holds one thread per chunk (`certroa.threads`) and
            # restores the caller's count
            self._torch = torch

    def __getstate__(self):
        return {"n": self.n, "backend": self.backend, "_blob": self._blob}

    def __setstate__(self, state):
        # Workers receive the field once per chunk: reuse the tape and traced graphs built for an earlier chunk.
        self.__dict__.update(state)
        key = (self._blob, self.backend)
        cached = _WORKER_CACHE.get(key)
        if cached is None:
            self._build()
            if self.backend == "torch":
                self._trace()
            _WORKER_CACHE.clear()  # one system per worker at a time is the common case; keep memory flat
            _WORKER_CACHE[key] = {k: v for k, v in self.__dict__.items() if k.startswith("_")}
        else:
            self.__dict__.update(cached)

    # -- numpy ------------------------------------------------------------------------------------
    def _f_numpy(self, X: np.ndarray) -> np.ndarray:
        vals = self._tape.run(list(X), numpy_ops(), const=float, sq=np.square)
        out = np.empty_like(X)
        for i, v in enumerate(vals):
            out[i] = v
        return out

    # -- torch ------------------------------------------------------------------------------------
    def _f_torch(self, X):
        from certroa.systems.tape import torch_ops

        torch = self._torch
        vals = self._tape.run(list(X.unbind(0)), torch_ops(), const=float, sq=torch.square)
        return torch.stack([v if torch.is_tensor(v) else torch.zeros_like(X[0]) + v for v in vals], 0)

    def _trace(self):
        torch = self._torch

        def step(x, k1, h, rtol, atol):
            return dopri_step(self._f_torch, x, k1, h, rtol, atol, torch)

        ex = torch.rand(self.n, 8, dtype=torch.float64)
        args = (ex, ex, torch.rand(8, dtype=torch.float64), torch.tensor(1e-6, dtype=torch.float64),
                torch.tensor(1e-9, dtype=torch.float64))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # tracer notes on python floats; the graph is purely elementwise
            self._traced = torch.jit.trace(step, args, check_trace=False)
            self._traced_f = torch.jit.trace(self._f_torch, (ex,), check_trace=False)

    # -- public ------------------------------------------------------------------------------------
    def __call__(self, X: np.ndarray) -> np.ndarray:
        """`(n, m)` C-contiguous float64 states -> `(n, m)` derivatives."""
        if self.backend == "numpy":
            return self._f_numpy(X)
        if self._traced is None:
            self._trace()
        with self._torch.inference_mode(), self._torch.jit.optimized_execution(False):
            return self._traced_f(self._torch.from_numpy(X)).numpy()

    def step(self, x: np.ndarray, k1: np.ndarray, h: np.ndarray, rtol: float, atol: float):
        """One DOPRI5 step: `(y (n, a), k7 (n, a), err_norm (a,))` (see `certroa.oracle.dopri`)."""
        if self.backend == "numpy":
            return dopri_step(self._f_numpy, x, k1, h, rtol, atol, np)
        if self._traced is None:
            self._trace()
        torch = self._torch
        # optimized_execution(False): no profiling-executor fusion or shape specialisation, whatever the global
        # torch settings, so every batch size runs the same kernels (measured: no speed cost).
        with torch.inference_mode(), torch.jit.optimized_execution(False):
            y, k7, en = self._traced(torch.from_numpy(x), torch.from_numpy(k1), torch.from_numpy(h),
                                     torch.tensor(rtol, dtype=torch.float64), torch.tensor(atol, dtype=torch.float64))
            return y.numpy(), k7.numpy(), en.numpy()
