"""A sum-of-squares program on cvxpy + clarabel: free polynomials, Gram-matrix SOS polynomials, `p in Sigma + I`.

    prog = SOSProgram(k, pairs)                       # k variables, angle pairs (s index, c index) of the ideal I
    V = prog.free(monomials(k, 4, 1))                 # unknown coefficients on a monomial basis
    prog.require_sos(V - l1, basis)                   # V - l1 = m^T Q m  (mod I),  Q >= 0
    beta = prog.scalar(); prog.solve(maximise=beta)

`require_sos(p, basis)` adds a Gram matrix `Q` (`len(basis)` square, PSD) and the linear equations
`reduce_ideal(p - m^T Q m) = 0` (`poly.reduce_ideal`: the normal form modulo the angle constraints, equivalent to
free multipliers of the equalities).  Gram bases are given in the reduced ring (`s_j` exponents 0 or 1), since any
polynomial is congruent to one there.  `size()` reports the Gram block sizes, unknowns and equations, the numbers to
quote when an SDP is too large to run.  The solution only *proposes*: nothing downstream trusts it.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from certroa.certificates.sos.poly import LinPoly, coefficient_rows, reduce_ideal


@dataclass
class ProgramSize:
    """Gram block sizes, unknowns (scalar entries, Gram matrices counted `b (b + 1) / 2`) and equality rows."""

    gram: list
    unknowns: int
    equations: int

    def as_dict(self) -> dict:
        return {"gram": list(self.gram), "unknowns": self.unknowns, "equations": self.equations}


class SOSProgram:
    """Unknowns, SOS constraints and one linear objective (module docstring)."""

    def __init__(self, k: int, pairs: list[tuple[int, int]]):
        self.k, self.pairs = int(k), list(pairs)
        self.blocks: list[tuple[str, int]] = []  # ("free", size) | ("gram", b), in column order
        self.n_cols = 0
        self.eqs: list[LinPoly] = []

    def _alloc(self, kind: str, size: int) -> int:
        start = self.n_cols
        self.blocks.append((kind, size))
        self.n_cols += size if kind == "free" else size * size
        return start

    def free(self, basis: np.ndarray) -> LinPoly:
        """A polynomial with unknown coefficients on the monomials `basis` `(N, k)`."""
        start = self._alloc("free", basis.shape[0])
        return LinPoly(basis.copy(), start + np.arange(basis.shape[0]), np.ones(basis.shape[0]))

    def scalar(self) -> LinPoly:
        """An unknown real number, as a constant polynomial."""
        return self.free(np.zeros((1, self.k), int))

    def sos(self, basis: np.ndarray) -> LinPoly:
        """`m^T Q m` for the monomial vector `m = z^basis` and an unknown PSD Gram matrix Q."""
        b = basis.shape[0]
        start = self._alloc("gram", b)
        i, j = np.meshgrid(np.arange(b), np.arange(b), indexing="ij")
        i, j = i.reshape(-1), j.reshape(-1)
        return LinPoly(basis[i] + basis[j], start + i + j * b, np.ones(i.size))  # column-major vec(Q)

    def require_sos(self, p: LinPoly, basis: np.ndarray) -> LinPoly:
        """Constrain `p in Sigma + I` with a Gram matrix on `basis`; returns the SOS part (`m^T Q m`)."""
        s = self.sos(basis)
        self.require_zero(p - s)
        return s

    def require_zero(self, p: LinPoly) -> None:
        self.eqs.append(reduce_ideal(p, self.pairs))

    def size(self) -> ProgramSize:
        gram = [b for kind, b in self.blocks if kind == "gram"]
        unknowns = sum(b for kind, b in self.blocks if kind == "free") + sum(b * (b + 1) // 2 for b in gram)
        rows = sum(np.unique(e.E, axis=0).shape[0] if e.E.shape[0] else 0 for e in self.eqs)
        return ProgramSize(gram, int(unknowns), int(rows))

    def solve(self, maximise: LinPoly | None = None, accept_inaccurate: bool = False):
        """Solve with clarabel; returns `(status, x)` (x the solution vector of unknowns, or None)."""
        import cvxpy as cp

        parts, grams = [], []
        for kind, size in self.blocks:
            if kind == "free":
                parts.append(cp.Variable(size))
            else:
                Q = cp.Variable((size, size), PSD=True)
                grams.append(Q)
                parts.append(cp.vec(Q, order="F"))
        x = cp.hstack(parts)
        rows = [coefficient_rows(e, self.n_cols) for e in self.eqs]
        A = sp.vstack([r[0] for r in rows]).tocsr()
        b = np.concatenate([r[1] for r in rows])
        cons = [A @ x + b == 0]
        obj = cp.Minimize(0)
        if maximise is not None:
            obj = cp.Maximize(cp.sum(cp.multiply(maximise.val, x[maximise.col])))
        prob = cp.Problem(obj, cons)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "solution may be inaccurate": the status says it
            try:
                prob.solve(solver=cp.CLARABEL)
            except cp.error.SolverError:
                return "solver_error", None
        ok = prob.status == "optimal" or (accept_inaccurate and prob.status == "optimal_inaccurate")
        return prob.status, (np.asarray(x.value, float) if ok and x.value is not None else None)
