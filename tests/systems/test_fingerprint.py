"""`System.fingerprint`: stable across loads, different between systems and for a one-ulp parameter change."""

from __future__ import annotations

import re
from importlib import resources

import casadi as ca
import numpy as np

import certroa
from certroa.systems.generic import from_equations, generic
from certroa.systems.transform import linear_change


def test_stable_across_two_loads(case):
    again = certroa.load_case(case.name)
    assert again is not case and again.fingerprint == case.fingerprint
    assert re.fullmatch(r"[0-9a-f]{64}", case.fingerprint)


def test_differs_between_the_paper_cases(cases):
    assert len({s.fingerprint for s in cases.values()}) == 3


def test_one_ulp_in_a_case_file_parameter(tmp_path):
    text = (resources.files("certroa.cases") / "case1.toml").read_text()
    d = float(np.nextafter(0.1, 1.0))
    assert "D = 0.1\n" in text
    (tmp_path / "case1_ulp.toml").write_text(text.replace("D = 0.1\n", f"D = {d!r}\n"))
    (tmp_path / "case1_copy.toml").write_text(text)
    base = certroa.load_case("case1")
    assert certroa.load_case(tmp_path / "case1_copy.toml").fingerprint == base.fingerprint  # name/path not hashed
    assert certroa.load_case(tmp_path / "case1_ulp.toml").fingerprint != base.fingerprint


def test_a_constant_invisible_in_the_printed_expression():
    """CasADi prints 6 digits: the two graphs print the same, the fingerprints differ."""
    c = float(np.nextafter(0.5, 1.0))
    a = generic(lambda x: ca.vertcat(x[1], -ca.sin(x[0]) - 0.5 * x[1]), 2)
    b = generic(lambda x: ca.vertcat(x[1], -ca.sin(x[0]) - c * x[1]), 2)
    assert str(a.f_expr) == str(b.f_expr) and a.fingerprint != b.fingerprint


def test_equations_parameters_and_coordinates_count():
    a = from_equations(["x2", "-sin(x1) - c*x2"], {"c": 0.5})
    assert from_equations(["x2", "-sin(x1) - c*x2"], {"c": 0.5}, name="other").fingerprint == a.fingerprint
    assert from_equations(["x2", "-sin(x1) - c*x2"], {"c": 0.25}).fingerprint != a.fingerprint
    assert from_equations(["x2", "-sin(x1) - 0.5*x2 - 0*x1"]).fingerprint != a.fingerprint
    T = np.array([[1.0, 0.1], [0.0, 1.0]])
    assert linear_change(a, T).fingerprint != a.fingerprint
