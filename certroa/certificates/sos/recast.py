"""Exact polynomial recasting of a vector field whose only non-polynomial terms are sin/cos of linear forms.

The field's CasADi graph is replayed into sympy (`Tape.run` with sympy operations).  Every argument of a sin or
cos must be affine in the state, `a . x + b`.  Angle coordinates: the distinct forms `a` (up to sign, shortest
first) are taken greedily while linearly independent, `theta = Phi x` (p of them); the state is completed by unit
vectors to `y = T x` (T invertible, angles first).  Every form must be an integer combination `a = N Phi`; then
`sin(N theta + b)`, `cos(N theta + b)` expand exactly (angle addition) into polynomials of

    s_j = sin(theta_j),   c_j = 1 - cos(theta_j),   with   s_j^2 + c_j^2 - 2 c_j = 0   (s_j^2 + (1 - c_j)^2 = 1),

and `s_j' = (1 - c_j) theta_j'`, `c_j' = s_j theta_j'`.  The recast state is `z = (s_1..s_p, c_1..c_p, y_rest)`
(k = n + p), its field F(z) polynomial, the SEP at z = 0.

* A radial (tree) network: the p = N - 1 line angle differences are the angle coordinates, a linear bijection
  from the COI angle deviations.
* A meshed network: the greedy choice keeps a spanning tree's line differences; every other line's difference is a
  signed sum of tree differences along the tree path (integer coefficients), so its sin/cos expands by angle
  addition; nothing is approximated.  A field whose forms are not integer combinations of the chosen ones (e.g.
  `sin(x1)` and `sin(sqrt(2) x1)`) is refused with an error naming the form.
* A polynomial field needs no recasting (p = 0, T = I).
An angle coordinate that appears outside sin/cos (`theta' = theta`, `theta^2`, ...) is refused: z would not
determine the field.  So are exp, log, sqrt, tanh, ... of the state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from certroa.certificates.sos.poly import Poly
from certroa.errors import ModelError
from certroa.systems.tape import Tape


def _sympy_ops():
    import sympy

    return {ca.OP_SIN: sympy.sin, ca.OP_COS: sympy.cos, ca.OP_TAN: sympy.tan, ca.OP_EXP: sympy.exp,
            ca.OP_LOG: sympy.log, ca.OP_SQRT: sympy.sqrt, ca.OP_TANH: sympy.tanh, ca.OP_ATAN: sympy.atan,
            ca.OP_FABS: sympy.Abs, ca.OP_POW: lambda a, b: a**b, ca.OP_CONSTPOW: lambda a, b: a**b,
            ca.OP_SIGN: sympy.sign}


def field_to_sympy(system):
    """`(xs, rows)`: sympy symbols `x1..xn` and the n components of f as sympy expressions."""
    import sympy

    xs = sympy.symbols(f"x1:{system.n + 1}")
    rows = Tape(system.x_sym, system.f_expr).run(list(xs), _sympy_ops(), const=lambda c: sympy.Float(c, 17),
                                                 sq=lambda a: a**2)
    return xs, [sympy.sympify(r) for r in rows]


@dataclass
class Recast:
    """The polynomial system `z' = F(z)` (module docstring).

    Attributes:
        n, p, k: state dimension, number of angle coordinates, `k = n + p` recast variables.
        T: `(n, n)`, `y = T x` (first p rows the angle forms Phi).
        F: k polynomials in z.
        pairs: `(s index, c index)` per angle, the ideal's generators `s^2 + c^2 - 2c`.
        names: variable names of z (`s1.., c1.., y..`).
    """

    n: int
    p: int
    T: np.ndarray
    F: list
    names: list = field(default_factory=list)

    @property
    def k(self) -> int:
        return self.n + self.p

    @property
    def pairs(self) -> list[tuple[int, int]]:
        return [(j, self.p + j) for j in range(self.p)]

    @property
    def binary(self) -> tuple[int, ...]:
        """Indices of the s variables (exponent 0 or 1 in the reduced ring)."""
        return tuple(range(self.p))

    def z_of_x(self, x):
        """z as a CasADi SX `(k, 1)` of the `(n, 1)` SX state x (sin / cos of the angle forms, then the rest)."""
        y = ca.mtimes(ca.DM(self.T), x)
        th = y[:self.p]
        return ca.vertcat(ca.sin(th), 1 - ca.cos(th), y[self.p:])

    def z_numpy(self, X: np.ndarray) -> np.ndarray:
        """`(m, k)` recast states of the `(m, n)` states X."""
        Y = np.asarray(X, float) @ self.T.T
        return np.column_stack([np.sin(Y[:, :self.p]), 1 - np.cos(Y[:, :self.p]), Y[:, self.p:]])

    def lift(self, M: np.ndarray) -> Poly:
        """The quadratic form `y^T M y` (M `(n, n)` in y coordinates) as a polynomial in z: `theta_j` replaced by
        `s_j`, plus `M_jj c_j^2` per angle so that the result is positive definite on the variety when M is
        (`M_jj (s_j^2 + c_j^2) = 2 M_jj (1 - cos theta_j)`)."""
        k, p = self.k, self.p
        zeta = [Poly.var(k, j) for j in range(p)] + [Poly.var(k, 2 * p + r) for r in range(self.n - p)]
        out = Poly.zero(k)
        for i in range(self.n):
            for j in range(self.n):
                if M[i, j] != 0:
                    out = out + zeta[i] * zeta[j] * float(M[i, j])
        for j in range(p):
            out = out + Poly.var(k, p + j) * Poly.var(k, p + j) * float(M[j, j])
        return out


def _affine(arg, xs):
    import sympy

    try:
        P = sympy.Poly(sympy.expand(arg), *xs)
    except sympy.PolynomialError:
        P = None
    if P is None or P.total_degree() > 1:
        raise ModelError(f"SOS recasting needs sin/cos of linear forms of the state; got sin/cos({arg})")
    a = np.array([float(P.coeff_monomial(x)) for x in xs])
    return a, float(P.coeff_monomial(1))


def _choose_angles(forms: list[np.ndarray], n: int, tol: float = 1e-9) -> np.ndarray:
    """Greedy independent set of the forms, shortest (l1) first; `(p, n)`."""
    basis = []
    for a in sorted(forms, key=lambda v: (np.abs(v).sum(), tuple(-np.abs(v)))):
        cand = np.vstack(basis + [a])
        if np.linalg.matrix_rank(cand, tol=tol * max(1.0, np.abs(cand).max())) == len(basis) + 1:
            basis.append(a)
    return np.asarray(basis, float).reshape(-1, n)


def _integer_combination(a: np.ndarray, Phi: np.ndarray) -> np.ndarray:
    N, *_ = np.linalg.lstsq(Phi.T, a, rcond=None)
    Ni = np.round(N)
    if not np.allclose(Phi.T @ Ni, a, rtol=0, atol=1e-9 * max(1.0, np.abs(a).max())):
        raise ModelError(f"SOS recasting: the angle form {np.round(a, 6).tolist()} is not an integer combination "
                         f"of the chosen angle coordinates {np.round(Phi, 6).tolist()}; sin/cos of it has no exact "
                         "polynomial form in their sines and cosines")
    return Ni.astype(int)


def _trig_poly(N, b, S, C):
    """`(cos(N theta + b), sin(N theta + b))` in the sympy symbols S (sines) and C (= 1 - c, cosines)."""
    import sympy

    co, si = sympy.cos(sympy.Float(b, 17)), sympy.sin(sympy.Float(b, 17))
    for j, nj in enumerate(N):
        for _ in range(abs(int(nj))):
            sj = S[j] if nj > 0 else -S[j]
            co, si = co * C[j] - si * sj, si * C[j] + co * sj
    return sympy.expand(co), sympy.expand(si)


def recast(system) -> Recast:
    """The exact polynomial recasting of `system` (module docstring)."""
    import sympy

    xs, rows = field_to_sympy(system)
    n = system.n
    trig = set()
    for r in rows:
        funcs = {type(f) for f in r.atoms(sympy.Function)}
        bad = funcs - {sympy.sin, sympy.cos}
        if bad:
            raise ModelError(f"SOS recasting handles polynomials and sin/cos of linear forms only; the field uses "
                             f"{sorted(b.__name__ for b in bad)}")
        trig |= r.atoms(sympy.sin, sympy.cos)
    args = {t: _affine(t.args[0], xs) for t in trig}
    forms = []
    for a, _ in args.values():
        if not any(np.allclose(a, f) or np.allclose(a, -f) for f in forms):
            forms.append(a)
    Phi = _choose_angles(forms, n)
    p = Phi.shape[0]
    T = Phi.copy()
    for i in range(n):  # complete by unit vectors
        if T.shape[0] == n:
            break
        cand = np.vstack([T, np.eye(n)[i]])
        if np.linalg.matrix_rank(cand) == T.shape[0] + 1:
            T = cand
    T = T.reshape(n, n)
    S = sympy.symbols(f"s1:{p + 1}") if p else ()
    Cc = sympy.symbols(f"c1:{p + 1}") if p else ()
    Yr = sympy.symbols(f"y{p + 1}:{n + 1}") if n > p else ()
    Th = sympy.symbols(f"theta1:{p + 1}") if p else ()
    C = [1 - c for c in Cc]
    sub = {}
    for t, (a, b) in args.items():
        co, si = _trig_poly(_integer_combination(a, Phi), b, S, C)
        sub[t] = si if isinstance(t, sympy.sin) else co
    Tinv = np.linalg.inv(T)
    yall = list(Th) + list(Yr)
    xsub = {xs[i]: sum(sympy.Float(Tinv[i, j], 17) * yall[j] for j in range(n)) for i in range(n)}
    rows = [r.xreplace(sub).xreplace(xsub) for r in rows]
    ydot = [sympy.expand(sum(sympy.Float(T[i, j], 17) * rows[j] for j in range(n))) for i in range(n)]
    for i, e in enumerate(ydot):
        if e.free_symbols & set(Th):
            raise ModelError(f"SOS recasting: an angle coordinate enters y{i + 1}' outside sin/cos; the field is not "
                             "a polynomial of (sin, 1 - cos) of the angles and the other states")
    zs = list(S) + list(Cc) + list(Yr)
    zdot = [sympy.expand((1 - Cc[j]) * ydot[j]) for j in range(p)] + [sympy.expand(S[j] * ydot[j]) for j in range(p)]
    zdot += ydot[p:]
    F = [_to_poly(e, zs) for e in zdot]
    names = [str(z) for z in zs]
    return Recast(n, p, T, F, names)


def _to_poly(expr, zs) -> Poly:
    import sympy

    k = len(zs)
    if not zs:
        return Poly.zero(0)
    P = sympy.Poly(expr, *zs)
    terms = P.terms()
    E = np.array([t[0] for t in terms], int).reshape(-1, k)
    c = np.array([float(t[1]) for t in terms])
    return Poly(E, c).compact()
