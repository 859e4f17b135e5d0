"""`ExpressionSublevel`: the region `{x in D : V(x) <= c}` of a user's V, D an axis box.

D is the verifier's domain: it proved `V > c` on the faces of D, so the set is a union of components of
`{V <= c}`; with `Vdot < 0` proven on it outside a verified SEP set it lies in the ROA (`verifier` docstring).
With `coords` M the set is `{x = M y : y in D, V(y) <= c}`: V and D live in linear coordinates y (e.g. the line
angle differences of a network, where a box around the SEP's component avoids the 2 pi-periodic copies of
`{V <= c}`), and `contains` maps states by `y = M^-1 x`.  V is stored as CasADi's `Function.serialize()` text
(and the formula, when V came as one), so the file reloads without the code that built V; `contains` replays the
expression with numpy (`Tape.numpy`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from certroa.digest import digest
from certroa.errors import RegionFileError
from certroa.regions.base import Region, register
from certroa.systems.tape import Tape


def serialized(x: ca.SX, expr: ca.SX) -> str:
    """CasADi's `Function.serialize()` text of `V(x) = expr`, with the state renamed `x1..xn` (the text holds the
    symbols' names; with fixed names it is the same through a save / load round trip and for a V written in y)."""
    xs = ca.vertcat(*[ca.SX.sym(f"x{i + 1}") for i in range(x.numel())])
    return ca.Function("V", [xs], [ca.substitute(expr, x, xs)]).serialize()


def expression_identity(x: ca.SX, expr: ca.SX, formula: str | None = None) -> dict:
    """`{"type": "expression", "digest", "formula"}`: V identified by the digest of its serialised function."""
    return {"type": "expression", "digest": digest(serialized(x, expr)), "formula": formula}


@register
class ExpressionSublevel(Region):
    """`{x : lo <= x <= hi, V(x) <= c}` for a scalar SX expression V.

    Args:
        expr: scalar SX expression of `x`.
        x: `(n, 1)` SX state symbol.
        c: level.
        lo, hi: `(n,)` corners of the domain box D.
        formula: the formula text V came from, if any (stored for the reader; the serialised function is used).
        coords: optional `(n, n)` M with `x = M y`; V, lo, hi are then in y (module docstring).
    """

    type_name = "expression_sublevel"

    def __init__(self, expr: ca.SX, x: ca.SX, c: float, lo, hi, formula: str | None = None, name="expression",
                 kind="reference", status="inconclusive", evidence=None, coords=None, proof=None):
        super().__init__(int(x.numel()), name, kind, status, evidence, proof)
        self.expr, self.x, self.c, self.formula = ca.SX(expr), x, float(c), formula
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self.coords = None if coords is None else np.asarray(coords, float)
        self._tape = Tape(x, self.expr)

    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        """`(lo, hi)` in x: the domain box (or, with coords, the bounding box of its image), containing the region."""
        if self.coords is None:
            return self.lo.copy(), self.hi.copy()
        mid, half = self.coords @ (0.5 * (self.lo + self.hi)), np.abs(self.coords) @ (0.5 * (self.hi - self.lo))
        return mid - half * (1 + 1e-12), mid + half * (1 + 1e-12)

    def to_own(self, X: np.ndarray) -> np.ndarray:
        """States `(m, n)` in the coordinates of V and D (`y = M^-1 x`; unchanged without coords)."""
        X = np.asarray(X, float)
        return X if self.coords is None else np.linalg.solve(self.coords, X.T).T

    def expression_in(self, x: ca.SX) -> ca.SX:
        """V as an SX expression of the `(n, 1)` state x of the original system."""
        y = x if self.coords is None else ca.mtimes(ca.DM(np.linalg.inv(self.coords)), x)
        return ca.substitute(self.expr, self.x, y)

    def sublevel_set(self) -> dict:
        """V (its serialised function's digest), c, the box D and the coordinates M (`Region.sublevel_set`)."""
        return {"candidate": {"type": "expression", "digest": digest(self._arrays()[1]["function"].item())},
                "level": self.c, "domain": {"lo": self.lo.tolist(), "hi": self.hi.tolist()},
                "coords": None if self.coords is None else self.coords.tolist()}

    def value(self, X: np.ndarray) -> np.ndarray:
        """`(m,)` V at the rows of `X` `(m, n)` (float64 replay of the expression; X in the original coordinates)."""
        return self._tape.numpy(self.to_own(X)).reshape(-1)

    def _contains(self, X):
        X = self.to_own(X)
        inside = np.all((X >= self.lo) & (X <= self.hi), axis=1)
        out = np.zeros(X.shape[0], bool)
        if inside.any():
            out[inside] = self._tape.numpy(X[inside]).reshape(-1) <= self.c
        return out

    def _arrays(self):
        arrays = {"function": np.array(serialized(self.x, self.expr)), "lo": self.lo, "hi": self.hi}
        if self.coords is not None:
            arrays["coords"] = self.coords
        return {"c": self.c, "formula": self.formula}, arrays

    @classmethod
    def _from_arrays(cls, params, arrays, common):
        n = int(common["n"])
        try:
            fun = ca.Function.deserialize(str(arrays["function"]))
        except RuntimeError as exc:  # e.g. written by another CasADi version
            raise RegionFileError(f"cannot rebuild V from the stored CasADi function ({exc}); formula stored: "
                                  f"{params.get('formula')!r}") from None
        x = ca.vertcat(*[ca.SX.sym(f"x{i + 1}") for i in range(n)])
        return cls(fun(x), x, params["c"], arrays["lo"], arrays["hi"], params.get("formula"), common["name"],
                   common["kind"], common["status"], common["evidence"], arrays.get("coords"))
