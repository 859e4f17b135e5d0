"""`BatchField`: the system's vector field on a `(n, m)` batch, picklable so process and Dask workers get it.

The field is the system's own CasADi graph (`System.x_sym`, `System.f_expr`) replayed by
`certroa.systems.tape.Tape`, so the oracle integrates exactly the equations every other stage uses.
States are laid out `(n, m)` (one contiguous row per coordinate) because the tape works column by column.

Backend choice, measured on this project's 2-core CPU (Case II, n = 4, 108 tape instructions, one thread):
torch on contiguous rows 46 ns per state per evaluation at m = 20 000, `System.f` (numpy on strided
columns) 190 ns, numpy on contiguous rows 134 ns, CasADi `Function.map(m)` (its VM, no compiler) 750 ns.
torch is the default; numpy is kept as a fallback setting.  Both are elementwise, so a state's derivative
does not depend on which other states share its batch.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from certroa.systems.tape import Tape, _numpy_ops


class BatchField:
    """`f` on `(n, m)` float64 arrays.

    Args:
        system: the System (only its CasADi graph is kept).
        backend: `torch` or `numpy`.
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
        if self.backend == "torch":
            import torch

            from certroa.systems.tape import _torch_ops

            torch.set_num_threads(1)  # workers parallelise across chunks; threads would oversubscribe
            self._torch, self._ops, self._sq = torch, _torch_ops(), torch.square
        else:
            self._torch, self._ops, self._sq = None, _numpy_ops(), np.square

    def __getstate__(self):
        return {"n": self.n, "backend": self.backend, "_blob": self._blob}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._build()

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """`(n, m)` C-contiguous float64 states -> `(n, m)` derivatives."""
        m = X.shape[1]
        if self._torch is None:
            vals = self._tape.run(list(X), self._ops, const=float, sq=self._sq)
            out = np.empty((self.n, m))
            for i, v in enumerate(vals):
                out[i] = v
            return out
        torch = self._torch
        with torch.inference_mode():
            vals = self._tape.run(list(torch.from_numpy(X)), self._ops, const=float, sq=self._sq)
            out = torch.empty((self.n, m), dtype=torch.float64)
            for i, v in enumerate(vals):
                out[i] = v
            return out.numpy()
