"""Formulas a user writes (a generic case's equations, a Lyapunov function `V`) parsed by a whitelist, never `eval`.

`parse_formula("-sin(x1) - c*x2", {"x1": x[0], "x2": x[1], "c": 0.5})` returns a CasADi SX expression.  The text
is parsed by Python's `ast` and walked; only these nodes are admitted:

* numbers (int or float literals, taken as float64), `pi`, and the names given (states as SX, parameters as numbers);
* unary `+ -` and binary `+ - * / **`;
* calls `f(arg)` of the functions `sin cos tan exp log sqrt tanh atan fabs abs` with one positional argument.

Everything else - attribute access, indexing, lambdas, comprehensions, comparisons, strings, keyword or starred
arguments, calls of any other name - is a CaseError naming the construct (so a shared case file cannot run code:
`().__class__.__mro__[1].__subclasses__()` is "attribute access").  Constant sub-expressions are folded in float64
and must stay finite, and a constant exponent on a non-constant base is limited to `|p| <= 100` (`9**9**9`,
`x1**1e20` are errors, not a hang or an inf in the model).  `^` gets the hint "use ** for powers".

Why by hand: the expression libraries that parse strings (sympy's `sympify`, numexpr) either use `eval` or do not
build CasADi graphs; the whitelist is a small `ast.NodeVisitor`-style walk.
"""

from __future__ import annotations

import ast
import difflib
import math
from typing import Any, Mapping

import casadi as ca

from certroa.errors import CaseError

#: admitted functions: name -> (CasADi function, float function for constant folding)
FUNCTIONS = {
    "sin": (ca.sin, math.sin), "cos": (ca.cos, math.cos), "tan": (ca.tan, math.tan), "exp": (ca.exp, math.exp),
    "log": (ca.log, math.log), "sqrt": (ca.sqrt, math.sqrt), "tanh": (ca.tanh, math.tanh),
    "atan": (ca.atan, math.atan), "fabs": (ca.fabs, math.fabs), "abs": (ca.fabs, math.fabs),
}
CONSTANTS = {"pi": math.pi}
RESERVED = frozenset(FUNCTIONS) | frozenset(CONSTANTS)
MAX_EXPONENT = 100.0
MAX_LENGTH = 20_000

_BINARY = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_FORBIDDEN_OPS = {ast.BitXor: "^ (use ** for powers)", ast.FloorDiv: "//", ast.Mod: "%", ast.MatMult: "@",
                  ast.LShift: "<<", ast.RShift: ">>", ast.BitOr: "|", ast.BitAnd: "&", ast.Not: "not",
                  ast.Invert: "~"}
_FORBIDDEN_NODES = {
    ast.Attribute: "attribute access (a.b)", ast.Subscript: "indexing (a[i])", ast.Lambda: "lambda",
    ast.ListComp: "comprehensions", ast.SetComp: "comprehensions", ast.DictComp: "comprehensions",
    ast.GeneratorExp: "comprehensions", ast.Compare: "comparisons", ast.BoolOp: "and / or",
    ast.IfExp: "if-else expressions", ast.NamedExpr: "assignments (:=)", ast.JoinedStr: "strings",
    ast.List: "lists", ast.Tuple: "tuples", ast.Set: "sets", ast.Dict: "dicts", ast.Starred: "starred arguments",
}


class _Walk:
    """Builds the expression bottom-up; a node gives a float (constant) or an SX."""

    def __init__(self, names: Mapping[str, Any], what: str):
        self.names, self.what = names, what

    def fail(self, problem: str):
        raise CaseError(f"{self.what}: {problem}")

    def build(self, node: ast.AST):
        method = getattr(self, f"_{type(node).__name__}", None)
        if method is None:
            self.fail(f"{_FORBIDDEN_NODES.get(type(node), type(node).__name__)} is not allowed; use numbers, "
                      f"names, + - * / **, parentheses and {', '.join(sorted(FUNCTIONS))}")
        return method(node)

    def _Expression(self, node):
        return self.build(node.body)

    def _Constant(self, node):
        v = node.value
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(f"{v!r} is not a number")
        try:
            return self.finite(float(v), repr(v))
        except OverflowError:
            self.fail(f"the number {v} is too large for float64")

    def _Name(self, node):
        name = node.id
        if name in CONSTANTS:
            return CONSTANTS[name]
        if name in FUNCTIONS:
            self.fail(f"{name} is a function: write {name}(...)")
        if name not in self.names:
            known = sorted(self.names) + sorted(CONSTANTS)
            close = difflib.get_close_matches(name, known + sorted(FUNCTIONS), n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            self.fail(f"unknown name {name!r}{hint}; use {', '.join(known)} or the functions "
                      f"{', '.join(sorted(FUNCTIONS))}")
        v = self.names[name]
        return float(v) if isinstance(v, (int, float)) else v

    def _UnaryOp(self, node):
        if not isinstance(node.op, (ast.UAdd, ast.USub)):
            self.fail(f"operator {_FORBIDDEN_OPS.get(type(node.op), type(node.op).__name__)} is not allowed")
        v = self.build(node.operand)
        return -v if isinstance(node.op, ast.USub) else v

    def _BinOp(self, node):
        op = type(node.op)
        if op not in _BINARY:
            self.fail(f"operator {_FORBIDDEN_OPS.get(op, op.__name__)} is not allowed; use + - * / **")
        a, b = self.build(node.left), self.build(node.right)
        if op is ast.Pow and isinstance(b, float) and not isinstance(a, float) and abs(b) > MAX_EXPONENT:
            self.fail(f"exponent {b:g} is too large (at most {MAX_EXPONENT:g} in magnitude)")
        if isinstance(a, float) and isinstance(b, float):
            return self.fold(op, a, b)
        return {ast.Add: lambda: a + b, ast.Sub: lambda: a - b, ast.Mult: lambda: a * b, ast.Div: lambda: a / b,
                ast.Pow: lambda: a ** b}[op]()

    def _Call(self, node):
        f = node.func
        if not isinstance(f, ast.Name):
            self.build(f)  # names the forbidden construct (attribute access, indexing, ...)
            self.fail(f"{ast.unparse(f)!r} cannot be called; the functions are {', '.join(sorted(FUNCTIONS))}")
        if f.id not in FUNCTIONS:
            shown = f.id
            close = difflib.get_close_matches(shown, sorted(FUNCTIONS), n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            self.fail(f"{shown!r} cannot be called{hint}; the functions are {', '.join(sorted(FUNCTIONS))}")
        if node.keywords or len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
            self.fail(f"{f.id}() takes exactly one positional argument")
        v = self.build(node.args[0])
        sx_fn, float_fn = FUNCTIONS[f.id]
        if isinstance(v, float):
            try:
                return self.finite(float_fn(v), f"{f.id}({v!r})")
            except (ValueError, OverflowError):
                self.fail(f"{f.id}({v!r}) is not defined / overflows")
        return sx_fn(v)

    def fold(self, op, a: float, b: float) -> float:
        text = f"{a!r} {_BINARY[op]} {b!r}"
        try:
            v = {ast.Add: lambda: a + b, ast.Sub: lambda: a - b, ast.Mult: lambda: a * b, ast.Div: lambda: a / b,
                 ast.Pow: lambda: math.pow(a, b)}[op]()
        except ZeroDivisionError:
            self.fail(f"division by zero in {text}")
        except (OverflowError, ValueError):
            self.fail(f"{text} is not a finite real number")
        return self.finite(v, text)

    def finite(self, v: float, text: str) -> float:
        if not math.isfinite(v):
            self.fail(f"{text} is not a finite number")
        return v


def parse_formula(text: str, names: Mapping[str, Any], *, what: str = "formula") -> ca.SX:
    """CasADi SX expression of `text` (module docstring); `names` maps each admitted name to an SX (a state) or a
    number (a parameter).  Raises CaseError with a short message saying what is not allowed and what is."""
    if not isinstance(text, str):
        raise CaseError(f"{what}: expected a string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise CaseError(f"{what}: longer than {MAX_LENGTH} characters")
    bad = sorted(set(names) & RESERVED)
    if bad:
        raise CaseError(f"{what}: {bad} are reserved (functions and pi); rename them")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        hint = "; use ** for powers" if "^" in text else ""
        raise CaseError(f"{what}: not a formula ({exc.msg}){hint}") from None
    except (RecursionError, MemoryError, ValueError):
        raise CaseError(f"{what}: too deeply nested or malformed") from None
    try:
        out = _Walk(names, what).build(tree)
    except RecursionError:
        raise CaseError(f"{what}: too deeply nested") from None
    return ca.SX(out)
