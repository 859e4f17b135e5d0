"""Case files: the built-ins load, user files work the same way, bad input gets a clear error."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import certroa
from certroa.errors import CaseError, CertroaError, ModelError

NETWORK = """
name = "tri"
[system]
kind = "network"
[[system.unit]]
H = 4
D = 0.8
E = 1.0
P = 0.3
[[system.unit]]
H = 3
D = 0.6
E = 1.0
P = -0.1
[[system.unit]]
H = 2
D = 0.4
E = 1.0
P = 0.0
[[system.line]]
from = 1
to = 2
R = 0.02
X = 0.4
[[system.line]]
from = 2
to = 3
R = 0.02
X = 0.5
"""


def _write(tmp_path, text, name="user.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_builtin_cases_have_the_paper_dimensions(cases):
    assert [cases[c].n for c in ("case1", "case2", "case3")] == [2, 4, 6]
    assert cases["case1"].evaluation.window == 1.0 and cases["case1"].evaluation.samples == 200_000
    assert len(cases["case2"].evaluation.slices) == 6 and len(cases["case3"].evaluation.slices) == 15


def test_case2_parameters_are_table_ii(cases):
    units = cases["case2"].meta["units"]
    assert [u["H"] for u in units] == [8, 6, 5]
    assert [u["P"] for u in units] == [0.7163, 1.63, 0.85]
    lines = [(ln["src"], ln["dst"], ln["R"], ln["X"]) for ln in cases["case2"].meta["lines"]]
    assert lines[2] == (2, 3, 0.1733, 0.8852)


def test_user_network_file_loads_like_a_builtin(tmp_path):
    s = certroa.load_case(_write(tmp_path, NETWORK))
    assert s.name == "tri" and s.n == 4
    assert np.max(np.abs(s.f(np.zeros((1, 4))))) < 1e-10
    assert np.all(s.eigenvalues.real < 0)


def test_generic_system_from_equations(tmp_path):
    s = certroa.load_case(_write(tmp_path, """
        [system]
        kind = "generic"
        equations = ["x2", "-sin(x1) - c*x2"]
        params = { c = 0.5 }
        [evaluation]
        window = 2.0
    """))
    X = np.array([[0.3, -0.2]])
    assert np.allclose(s.f(X), [[-0.2, -np.sin(0.3) + 0.1]])
    assert s.evaluation.slices == ((0, 1),)


def test_generic_system_from_python():
    from certroa.systems import generic

    s = generic(lambda x: [x[1], -x[0] - x[1] + x[0] ** 3], n=2, name="duffing")
    assert np.allclose(s.f(np.array([[0.5, 0.0]])), [[0.0, -0.5 + 0.125]])


def _unit_table(**kw):
    u = {"H": 4, "D": 0.8, "E": 1.0, "P": 0.1}
    u.update(kw)
    return "\n".join(f"{k} = {v}" for k, v in u.items())


def _net(units, lines):
    s = '[system]\nkind = "network"\n'
    for u in units:
        s += "[[system.unit]]\n" + u + "\n"
    for a, b, r, x in lines:
        s += f"[[system.line]]\nfrom = {a}\nto = {b}\nR = {r}\nX = {x}\n"
    return s


BAD = {
    "non-positive H": (_net([_unit_table(H=0), _unit_table()], [(1, 2, 0.01, 0.3)]), CaseError, "inertia"),
    "negative damping": (_net([_unit_table(D=-0.8), _unit_table()], [(1, 2, 0.01, 0.3)]), CaseError, "damping"),
    "line to missing unit": (_net([_unit_table(), _unit_table()], [(1, 3, 0.01, 0.3)]), CaseError, "names unit 3"),
    "zero impedance": (_net([_unit_table(), _unit_table()], [(1, 2, 0, 0)]), CaseError, "zero impedance"),
    "disconnected": (_net([_unit_table()] * 3, [(1, 2, 0.01, 0.3)]), CaseError, "disconnected"),
    "duplicate line": (_net([_unit_table()] * 2, [(1, 2, 0.01, 0.3), (2, 1, 0.02, 0.3)]), CaseError, "duplicate"),
    "unequal D/M": (_net([_unit_table(D=0.5), _unit_table()], [(1, 2, 0.01, 0.3)]), ModelError, "ratios"),
    "no SEP network": (_net([_unit_table(P=6.0), _unit_table(P=-6.0)], [(1, 2, 0.01, 0.3)]), ModelError,
                       "no equilibrium"),
    "no SEP smib": ('[system]\nkind = "smib"\nM = 1\nD = 0.1\nPm = 3.0\nPmax = 2.5\n', ModelError, "no stable"),
    "SEP not asymptotically stable": ('[system]\nkind = "smib"\nM = 1\nD = 0.0\nPm = 1.0\nPmax = 2.5\n',
                                      ModelError, "not asymptotically stable"),
    "malformed TOML": ('[system\nkind = "smib"\n', CaseError, "malformed TOML"),
    "unknown top-level key": ('colour = "red"\n[system]\nkind = "smib"\nM = 1\nD = 0.1\nPm = 1\nPmax = 2\n',
                              CaseError, "unknown key"),
    "unknown unit key": (_net([_unit_table(Hx=3), _unit_table()], [(1, 2, 0.01, 0.3)]), CaseError, "unknown key"),
    "unknown system kind": ('[system]\nkind = "dc-grid"\n', CaseError, "unknown system kind"),
    "missing key": ('[system]\nkind = "smib"\nM = 1\nD = 0.1\nPm = 1\n', CaseError, "missing required key 'Pmax'"),
    "non-numeric value": ('[system]\nkind = "smib"\nM = "one"\nD = 0.1\nPm = 1\nPmax = 2\n', CaseError,
                          "must be a number"),
    "generic origin not equilibrium": ('[system]\nkind = "generic"\nequations = ["x2", "1 - x1"]\n', ModelError,
                                       "not an equilibrium"),
    "generic bad equation": ('[system]\nkind = "generic"\nequations = ["x2", "-sinn(x1)"]\n', CaseError,
                             "cannot parse equation 2"),
    "bad slice": ('[system]\nkind = "smib"\nM = 1\nD = 0.1\nPm = 1\nPmax = 2\n[evaluation]\nslices = ["x1,x5"]\n',
                  CaseError, "slice"),
}


@pytest.mark.parametrize("kind", sorted(BAD))
def test_bad_input_raises_a_clear_error(tmp_path, kind):
    text, exc, words = BAD[kind]
    with pytest.raises(exc, match=words) as info:
        certroa.load_case(_write(tmp_path, text))
    assert isinstance(info.value, CertroaError)


def test_unknown_case_name_lists_the_builtins():
    with pytest.raises(CaseError, match="case1"):
        certroa.load_case("case9")


def test_cli_info_prints_the_model_summary():
    out = subprocess.run([sys.executable, "-m", "certroa", "info", "case2"], capture_output=True, text=True, check=True)
    assert "n         4" in out.stdout
    assert out.stdout.count("-0.05000000") == 4
    assert "sup||Df||_2 <=" in out.stdout


def test_cli_reports_bad_case_without_traceback(tmp_path):
    p = _write(tmp_path, '[system]\nkind = "smib"\nM = -1\nD = 0.1\nPm = 1\nPmax = 2\n')
    out = subprocess.run([sys.executable, "-m", "certroa", "info", str(p)], capture_output=True, text=True)
    assert out.returncode == 2
    assert "inertia M must be positive" in out.stderr and "Traceback" not in out.stderr
