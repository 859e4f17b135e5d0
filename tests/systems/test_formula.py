"""Formulas are parsed by a whitelist (`systems.formula`), never evaluated: escapes are CaseErrors, examples parse."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from certroa.errors import CaseError
from certroa.systems.formula import parse_formula
from certroa.systems.generic import from_equations
from certroa.systems.tape import Tape

X = ca.SX.sym("x", 2)
NAMES = {"x1": X[0], "x2": X[1], "c": 0.5}


@pytest.mark.parametrize("text, words", [
    ("().__class__.__mro__[1].__subclasses__()", "attribute access"),
    ("x1.__class__", "attribute access"),
    ("[].__class__.__base__.__subclasses__()[0]", "indexing|attribute"),
    ("x1[0]", "indexing"),
    ("(lambda: 1)()", "lambda"),
    ("[i for i in (1, 2)]", "comprehensions"),
    ("sum(i for i in (1, 2))", "'sum' cannot be called"),
    ("__import__('os').system('true')", "attribute access"),
    ("__import__('os')", "'__import__' cannot be called"),
    ("eval('1')", "'eval' cannot be called"),
    ("open('/etc/passwd')", "'open' cannot be called"),
    ("sin(x=1)", "one positional argument"),
    ("sin(*[x1])", "one positional argument"),
    ("sin(x1, x2)", "one positional argument"),
    ("x1(2)", "'x1' cannot be called"),
    ("9**9**9", "not a finite"),
    ("x1**1e20", "exponent 1e\\+20 is too large"),
    ("x1**(9**9)", "too large"),
    ("10**400 * x1", "not a finite"),
    ("1/0 + x1", "division by zero"),
    ("x1^2", "use \\*\\* for powers"),
    ("x1 ^", "use \\*\\* for powers"),
    ("x1 // 2", "operator //"),
    ("x1 if x2 else 0", "if-else"),
    ("x1 < 2", "comparisons"),
    ("x1 and x2", "and / or"),
    ("'x1'", "not a number"),
    ("True * x1", "not a number"),
    ("1j * x1", "not a number"),
    ("(x := 1)", "assignments"),
    ("f'{x1}'", "strings"),
    ("import os", "not a formula"),
    ("y + x1", "unknown name 'y'"),
    ("x3", "did you mean 'x[12]'"),
    ("sinn(x1)", "did you mean 'sin'"),
    ("sin", "sin is a function"),
    ("log(-1) * x1", "not defined"),
    ("+".join(["x1"] * 12000), "longer than"),
])
def test_escapes_and_mistakes_are_short_case_errors(text, words):
    with pytest.raises(CaseError, match=words) as info:
        parse_formula(text, NAMES, what="V")
    msg = str(info.value)
    assert msg.startswith("V: ") and len(msg) < 300 and "Traceback" not in msg
    assert info.value.__cause__ is None


def test_parsed_expression_matches_numpy():
    text = "-sin(x1) - c*x2 + x1**3/3 - 2**-1*tanh(x2) + pi*atan(x1) + abs(x2) + sqrt(exp(x1)) + log(1 + x1**2)" \
           " + cos(x2)**2 - tan(0.1*x1) + fabs(-x1) + x1**x1**0"
    expr = parse_formula(text, NAMES)
    Z = np.random.default_rng(0).uniform(-1, 1, (200, 2))
    x1, x2, c = Z[:, 0], Z[:, 1], 0.5
    ref = (-np.sin(x1) - c * x2 + x1**3 / 3 - 2**-1 * np.tanh(x2) + np.pi * np.arctan(x1) + np.abs(x2)
           + np.sqrt(np.exp(x1)) + np.log(1 + x1**2) + np.cos(x2) ** 2 - np.tan(0.1 * x1) + np.abs(-x1) + x1)
    assert np.allclose(Tape(X, expr).numpy(Z)[:, 0], ref, rtol=1e-13, atol=1e-13)


def test_constants_fold_like_python_floats():
    expr = parse_formula("0.1*3*x1 + 1/3", NAMES)
    assert float(ca.substitute(expr, X[0], 0.0)) == 1 / 3
    assert float(ca.substitute(expr, X[0], 1.0)) == 0.1 * 3 * 1.0 + 1 / 3


@pytest.mark.parametrize("equations, params", [
    (["x2", "-sin(x1) - c*x2"], {"c": 0.5}),                                     # README
    (["x2", "-sin(x1) - 0.5*x2"], None),                                         # systems.generic docstring
    (["x2", "-sin(x1) - D*x2"], {"D": 0.2}),                                     # from_equations docstring
    (["-x1 + 1e-300*(exp(800*x1) - 0.5*exp(800*x1))", "-x2"], None),            # issue #14 examples
    (["-x1 + 0.1*fabs(x2)", "-x2 + x1**2 - tanh(x1)*atan(x2) + sqrt(1 + x1**2) - 1"], None),
])
def test_shipped_and_documented_examples_parse(equations, params):
    s = from_equations(equations, params)
    assert s.n == len(equations) and np.all(np.isfinite(s.f(np.full((1, s.n), 0.1))))


def test_parameter_names_cannot_shadow_functions_states_or_pi():
    for bad in ({"pi": 3.0}, {"sin": 1.0}, {"x1": 1.0}, {"c": True}):
        with pytest.raises(CaseError):
            from_equations(["x2", "-x1 - c*x2"], bad)


@settings(derandomize=True, database=None, deadline=None, max_examples=400)
@given(st.text(alphabet="x12c()[]._+-*/^ ,'sinexpl=:lambda9", max_size=40))
def test_any_text_is_an_expression_or_a_case_error(text):
    try:
        out = parse_formula(text, NAMES)
    except CaseError:
        return
    assert isinstance(out, ca.SX)
