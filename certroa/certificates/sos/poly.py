"""Sparse multivariate polynomials as numpy arrays: fixed ones (`Poly`) and ones linear in SDP unknowns (`LinPoly`).

A polynomial in k variables is a list of terms: an exponent matrix `E` `(t, k)` (int) and coefficients `(t,)`.
`LinPoly` terms carry a column index `col` into the SDP's vector of unknowns (`col = -1`: a constant term), so a
parametric polynomial is `sum_t val_t x[col_t] z^E_t`; `coefficient_rows` turns "this polynomial is identically 0"
into sparse linear equations `A x + b = 0` (one row per monomial).

`reduce_ideal` rewrites a polynomial modulo the ideal `I = <s_j^2 + c_j^2 - 2 c_j>` of the angle constraints
(`s = sin(theta)`, `c = 1 - cos(theta)`): the rule `s_j^2 -> 2 c_j - c_j^2` until every `s_j` exponent is 0 or 1.
The generators have pairwise disjoint variables, so they are a Groebner basis for any order in which `s_j^2` leads,
and the result is the normal form: `q in I  <=>  reduce_ideal(q) = 0`.  Requiring `reduce_ideal(p - sigma) = 0`
is therefore the same as `p = sigma + sum_j lambda_j h_j` with free multiplier polynomials `lambda_j` of any degree
(the multiplier form of the equality constraints), without their coefficients as unknowns.

Why by hand: sympy's `Poly` handles fixed polynomials but not coefficients that are cvxpy unknowns, and the SOS
layers on PyPI either sit on picos (SumOfSquares) or are young ports (SOSTOOLS in Python); this is ~150 lines.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations_with_replacement

import numpy as np
import scipy.sparse as sp


def monomials(k: int, max_deg: int, min_deg: int = 0, binary: tuple[int, ...] = ()) -> np.ndarray:
    """All exponents `(N, k)` of total degree in `[min_deg, max_deg]`, graded order; variables in `binary` at most 1."""
    rows = []
    for d in range(min_deg, max_deg + 1):
        for combo in combinations_with_replacement(range(k), d):
            e = np.bincount(np.asarray(combo, int), minlength=k) if d else np.zeros(k, int)
            if all(e[b] <= 1 for b in binary):
                rows.append(e)
    return np.asarray(rows, int).reshape(-1, k)


def _merge(E: np.ndarray, keys: np.ndarray, val: np.ndarray):
    """Sum terms with equal `(E row, key)`; drop exact zeros."""
    if E.shape[0] == 0:
        return E, keys, val
    full = np.column_stack([E, keys])
    uniq, inv = np.unique(full, axis=0, return_inverse=True)
    s = np.bincount(inv.reshape(-1), weights=val, minlength=uniq.shape[0])
    keep = s != 0
    return uniq[keep, :-1], uniq[keep, -1], s[keep]


@dataclass
class Poly:
    """Fixed polynomial `sum_t c_t z^E_t` in k variables."""

    E: np.ndarray
    c: np.ndarray

    @property
    def k(self) -> int:
        return self.E.shape[1]

    @classmethod
    def zero(cls, k: int) -> "Poly":
        return cls(np.zeros((0, k), int), np.zeros(0))

    @classmethod
    def const(cls, k: int, value: float) -> "Poly":
        return cls(np.zeros((1, k), int), np.array([float(value)]))

    @classmethod
    def var(cls, k: int, i: int) -> "Poly":
        E = np.zeros((1, k), int)
        E[0, i] = 1
        return cls(E, np.ones(1))

    def compact(self) -> "Poly":
        E, _, c = _merge(self.E, np.zeros(self.E.shape[0], int), self.c)
        return Poly(E, c)

    def __add__(self, o):
        o = o if isinstance(o, Poly) else Poly.const(self.k, o)
        return Poly(np.vstack([self.E, o.E]), np.concatenate([self.c, o.c])).compact()

    def __neg__(self):
        return Poly(self.E, -self.c)

    def __sub__(self, o):
        return self + (-(o if isinstance(o, Poly) else Poly.const(self.k, o)))

    def __mul__(self, o):
        if not isinstance(o, Poly):
            return Poly(self.E, self.c * float(o))
        E = (self.E[:, None, :] + o.E[None, :, :]).reshape(-1, self.k)
        return Poly(E, np.outer(self.c, o.c).reshape(-1)).compact()

    __rmul__ = __mul__

    def diff(self, i: int) -> "Poly":
        keep = self.E[:, i] > 0
        E = self.E[keep].copy()
        c = self.c[keep] * E[:, i]
        E[:, i] -= 1
        return Poly(E, c)

    def degree(self) -> int:
        return int(self.E.sum(1).max()) if self.E.shape[0] else 0

    def __call__(self, Z: np.ndarray) -> np.ndarray:
        """Values at the rows of `Z` `(m, k)`; returns `(m,)`."""
        Z = np.atleast_2d(np.asarray(Z, float))
        return np.prod(Z[:, None, :] ** self.E[None, :, :], axis=2) @ self.c


@dataclass
class LinPoly:
    """Polynomial linear in the SDP unknowns: `sum_t val_t x[col_t] z^E_t` (`col_t = -1`: constant 1)."""

    E: np.ndarray
    col: np.ndarray
    val: np.ndarray

    @classmethod
    def of(cls, p: Poly) -> "LinPoly":
        return cls(p.E.copy(), -np.ones(p.E.shape[0], int), p.c.copy())

    def __add__(self, o):
        o = LinPoly.of(o) if isinstance(o, Poly) else o
        return LinPoly(np.vstack([self.E, o.E]), np.concatenate([self.col, o.col]), np.concatenate([self.val, o.val]))

    def __neg__(self):
        return LinPoly(self.E, self.col, -self.val)

    def __sub__(self, o):
        o = LinPoly.of(o) if isinstance(o, Poly) else o
        return self + (-o)

    def scale(self, a: float) -> "LinPoly":
        return LinPoly(self.E, self.col, self.val * float(a))

    def times(self, p: Poly) -> "LinPoly":
        """Product with a fixed polynomial."""
        k = self.E.shape[1]
        E = (self.E[:, None, :] + p.E[None, :, :]).reshape(-1, k)
        col = np.repeat(self.col, p.E.shape[0])
        val = np.outer(self.val, p.c).reshape(-1)
        E, col, val = _merge(E, col, val)
        return LinPoly(E, col, val)

    def diff(self, i: int) -> "LinPoly":
        keep = self.E[:, i] > 0
        E = self.E[keep].copy()
        val = self.val[keep] * E[:, i]
        E[:, i] -= 1
        return LinPoly(E, self.col[keep], val)

    def value(self, x: np.ndarray) -> Poly:
        """The fixed polynomial for a solution vector `x` of the unknowns."""
        v = np.where(self.col >= 0, x[np.maximum(self.col, 0)], 1.0) * self.val
        return Poly(self.E, v).compact()


def reduce_ideal(p, pairs: list[tuple[int, int]]):
    """Normal form of a `Poly` or `LinPoly` modulo `<s^2 + c^2 - 2c>` for each `(s index, c index)` (module doc)."""
    lin = isinstance(p, LinPoly)
    E, key, val = (p.E, p.col, p.val) if lin else (p.E, np.zeros(p.E.shape[0], int), p.c)
    for si, ci in pairs:
        while True:
            hit = E[:, si] >= 2
            if not hit.any():
                break
            Eh = E[hit].copy()
            Eh[:, si] -= 2
            E1, E2 = Eh.copy(), Eh.copy()
            E1[:, ci] += 1
            E2[:, ci] += 2
            E = np.vstack([E[~hit], E1, E2])
            key = np.concatenate([key[~hit], key[hit], key[hit]])
            val = np.concatenate([val[~hit], 2.0 * val[hit], -val[hit]])
    E, key, val = _merge(E, key, val)
    return LinPoly(E, key, val) if lin else Poly(E, val)


def coefficient_rows(p: LinPoly, n_cols: int) -> tuple[sp.csr_matrix, np.ndarray]:
    """`(A, b)` with `A x + b = 0` iff the parametric polynomial p is identically zero (one row per monomial)."""
    if p.E.shape[0] == 0:
        return sp.csr_matrix((0, n_cols)), np.zeros(0)
    _, row = np.unique(p.E, axis=0, return_inverse=True)
    row = row.reshape(-1)
    m = int(row.max()) + 1
    var = p.col >= 0
    A = sp.coo_matrix((p.val[var], (row[var], p.col[var])), shape=(m, n_cols)).tocsr()
    b = np.bincount(row[~var], weights=p.val[~var], minlength=m)
    return A, b
