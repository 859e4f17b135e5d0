"""Walk a CasADi SX expression graph with pluggable backends (numpy, torch, intervals).

The model equations are written once, as a CasADi SX expression.  `Tape` flattens the expression
into CasADi's own instruction list (`Function.instruction_id/input/output/constant`) and replays it
with the operations of a backend, so the numpy evaluator, the autograd-capable torch evaluator and
the interval-arithmetic bound all execute the *same* graph: there is no second copy of the equations
to drift out of sync.  Batching comes for free: each work variable is an array over the batch.
"""

from __future__ import annotations

from typing import Any, Callable

import casadi as ca
import numpy as np

from certroa.errors import ModelError
from certroa.systems.interval import Interval

Array = Any


def numpy_ops() -> dict[int, Callable]:
    return {
        ca.OP_SIN: np.sin, ca.OP_COS: np.cos, ca.OP_TAN: np.tan, ca.OP_EXP: np.exp,
        ca.OP_LOG: np.log, ca.OP_SQRT: np.sqrt, ca.OP_TANH: np.tanh, ca.OP_ATAN: np.arctan,
        ca.OP_FABS: np.abs, ca.OP_POW: np.power, ca.OP_CONSTPOW: np.power,
        ca.OP_SIGN: np.sign,  # the derivative of fabs
        ca.OP_INV: np.reciprocal,  # CasADi's 1/x
    }


def torch_ops() -> dict[int, Callable]:
    import torch

    return {
        ca.OP_SIN: torch.sin, ca.OP_COS: torch.cos, ca.OP_TAN: torch.tan, ca.OP_EXP: torch.exp,
        ca.OP_LOG: torch.log, ca.OP_SQRT: torch.sqrt, ca.OP_TANH: torch.tanh, ca.OP_ATAN: torch.atan,
        ca.OP_FABS: torch.abs, ca.OP_POW: torch.pow, ca.OP_CONSTPOW: torch.pow,
        ca.OP_SIGN: torch.sign, ca.OP_INV: torch.reciprocal,
    }


def interval_ops() -> dict[int, Callable]:
    return {
        ca.OP_SIN: Interval.sin, ca.OP_COS: Interval.cos, ca.OP_TAN: Interval.tan, ca.OP_EXP: Interval.exp,
        ca.OP_LOG: Interval.log,
        ca.OP_SQRT: Interval.sqrt, ca.OP_TANH: Interval.tanh, ca.OP_ATAN: Interval.atan,
        ca.OP_FABS: Interval.fabs, ca.OP_POW: Interval.pow, ca.OP_CONSTPOW: Interval.pow,
        ca.OP_SIGN: Interval.sign, ca.OP_INV: Interval.reciprocal,
    }


_BINARY = {
    ca.OP_ADD: lambda a, b: a + b,
    ca.OP_SUB: lambda a, b: a - b,
    ca.OP_MUL: lambda a, b: a * b,
    ca.OP_DIV: lambda a, b: a / b,
}
_UNARY_GENERIC = {
    ca.OP_NEG: lambda a: -a,
    ca.OP_TWICE: lambda a: a + a,
    ca.OP_ASSIGN: lambda a: a,
}


#: operation codes -> stable names (the instruction lists certroa exports, `certroa.export`)
OP_NAMES = {ca.OP_INPUT: "input", ca.OP_OUTPUT: "output", ca.OP_CONST: "const", ca.OP_ADD: "add", ca.OP_SUB: "sub",
            ca.OP_MUL: "mul", ca.OP_DIV: "div", ca.OP_POW: "pow", ca.OP_CONSTPOW: "constpow", ca.OP_NEG: "neg",
            ca.OP_TWICE: "twice", ca.OP_ASSIGN: "assign", ca.OP_SQ: "sq", ca.OP_SIN: "sin", ca.OP_COS: "cos",
            ca.OP_TAN: "tan", ca.OP_EXP: "exp", ca.OP_LOG: "log", ca.OP_SQRT: "sqrt", ca.OP_TANH: "tanh",
            ca.OP_ATAN: "atan", ca.OP_FABS: "fabs", ca.OP_SIGN: "sign", ca.OP_INV: "inv"}


class Tape:
    """Replayable instruction list of `fun(x) -> out` for a dense (n,) input and dense output.

    Args:
        x: `(n, 1)` CasADi SX symbol.
        expr: SX expression of any shape; it is densified and flattened column-major.
    """

    SUPPORTED = set(_BINARY) | set(_UNARY_GENERIC) | {ca.OP_SQ} | set(numpy_ops()) | {
        ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST}

    def __init__(self, x: ca.SX, expr: ca.SX):
        self.n = int(x.numel())
        self.shape = (int(expr.size1()), int(expr.size2()))
        fun = ca.Function("tape", [x], [ca.densify(expr)])
        self.code = []
        for k in range(fun.n_instructions()):
            op = fun.instruction_id(k)
            if op not in self.SUPPORTED:
                raise ModelError(f"operation code {op} in the model is not supported by certroa's evaluators; "
                                 "write the vector field with + - * / sin cos tan exp log sqrt tanh atan fabs pow")
            self.code.append((op, fun.instruction_input(k), fun.instruction_output(k), fun.instruction_constant(k)))
        self.ops = frozenset(op for op, *_ in self.code)  # which operations the graph uses (smoothness checks)
        self.n_work = fun.sz_w()
        self.n_out = self.shape[0] * self.shape[1]

    def run(self, columns: list, ops: dict[int, Callable], const: Callable[[float], Any], sq: Callable) -> list:
        """Replay the tape; `columns[i]` is input component i (array over the batch).

        Returns a list of `n_out` entries, column-major; entries that do not depend on the input are
        whatever `const` made of the constant.
        """
        w: list = [None] * self.n_work
        out: list = [const(0.0)] * self.n_out
        for op, inp, outp, c in self.code:
            if op == ca.OP_INPUT:
                w[outp[0]] = columns[inp[1]]
            elif op == ca.OP_OUTPUT:
                out[outp[1]] = w[inp[0]]
            elif op == ca.OP_CONST:
                w[outp[0]] = const(c)
            elif op in _BINARY:
                w[outp[0]] = _BINARY[op](w[inp[0]], w[inp[1]])
            elif op in _UNARY_GENERIC:
                w[outp[0]] = _UNARY_GENERIC[op](w[inp[0]])
            elif op == ca.OP_SQ:
                w[outp[0]] = sq(w[inp[0]])
            elif op in (ca.OP_POW, ca.OP_CONSTPOW):
                w[outp[0]] = ops[op](w[inp[0]], w[inp[1]])
            else:
                w[outp[0]] = ops[op](w[inp[0]])
        return out

    def instructions(self) -> list:
        """The instruction list with operation names: `[[op, inputs, outputs, constant or None], ...]`."""
        return [[OP_NAMES[op], [int(i) for i in inp], [int(o) for o in outp], float(c) if op == ca.OP_CONST else None]
                for op, inp, outp, c in self.code]

    # -- backends --------------------------------------------------------------------------------
    def numpy(self, X: np.ndarray) -> np.ndarray:
        """Evaluate on an `(m, n)` float64 array; returns `(m, *shape)` (shape squeezed for vectors)."""
        m = X.shape[0]
        cols = [X[:, i] for i in range(self.n)]
        vals = self.run(cols, numpy_ops(), const=float, sq=np.square)
        out = np.empty((m, self.n_out))
        for k, v in enumerate(vals):
            out[:, k] = v
        return self._reshape(out, m)

    def torch(self, X):
        """Evaluate on an `(m, n)` torch tensor, differentiably; returns `(m, *shape)`."""
        import torch

        m = X.shape[0]
        cols = [X[:, i] for i in range(self.n)]
        vals = self.run(cols, torch_ops(), const=float, sq=torch.square)
        vals = [v if torch.is_tensor(v) else torch.full((m,), v, dtype=X.dtype, device=X.device) for v in vals]
        out = torch.stack(vals, dim=1)
        if self.shape[1] == 1:
            return out
        return out.reshape(m, self.shape[1], self.shape[0]).transpose(1, 2)

    def interval(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Guaranteed enclosure over the boxes `[lo, hi]` (each `(m, n)`); returns `(lo, hi)` `(m, *shape)`."""
        m = lo.shape[0]
        cols = [Interval(lo[:, i], hi[:, i]) for i in range(self.n)]
        vals = self.run(cols, interval_ops(), const=lambda c: Interval(c), sq=Interval.sq)
        olo, ohi = np.empty((m, self.n_out)), np.empty((m, self.n_out))
        for k, v in enumerate(vals):
            v = Interval.lift(v)
            olo[:, k], ohi[:, k] = v.lo, v.hi
        return self._reshape(olo, m), self._reshape(ohi, m)

    def _reshape(self, flat: np.ndarray, m: int) -> np.ndarray:
        if self.shape[1] == 1:
            return flat
        # CasADi stores column-major: entry k is (k % rows, k // rows)
        return flat.reshape(m, self.shape[1], self.shape[0]).transpose(0, 2, 1)


