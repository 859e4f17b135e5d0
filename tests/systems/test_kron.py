"""Networks with load buses: Kron reduction against a direct solve and a hand-computed example; case files."""

import textwrap

import numpy as np
import pytest

import certroa
from certroa.errors import CaseError, ModelError
from certroa.systems.kron import Bus, kron_reduce
from certroa.systems.network import Line, Unit, admittance

THREE_BUS = """
name = "three_bus"
[system]
kind = "network"
[[system.bus]]
id = 1
[[system.bus]]
id = 2
[[system.bus]]
id = 3
P_load = 1.0
Q_load = 0.5
[[system.unit]]
H = 4
D = 0.8
E = 1.05
P = 0.6
bus = 1
X_int = 0.1
[[system.unit]]
H = 3
D = 0.6
E = 1.02
P = 0.4
bus = 2
X_int = 0.2
[[system.line]]
from = 1
to = 3
R = 0.0
X = 0.1
[[system.line]]
from = 2
to = 3
R = 0.0
X = 0.2
"""


def _write(tmp_path, text, name="net.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_three_bus_reduction_matches_the_hand_computation():
    """Star through load bus 3: y_a = 1/(j0.2) (X_int 0.1 + line 0.1), y_b = 1/(j0.4), y_L = 1 - 0.5j.
    Y_red = diag(y_a, y_b) - [y_a, y_b]^T [y_a, y_b] / (y_a + y_b + y_L), worked out by hand in fractions."""
    units = [Unit(4, 0.8, 1.05, 0.6, bus=1, X_int=0.1), Unit(3, 0.6, 1.02, 0.4, bus=2, X_int=0.2)]
    lines = [Line(1, 3, 0.0, 0.1), Line(2, 3, 0.0, 0.2)]
    buses = [Bus(1), Bus(2), Bus(3, P_load=1.0, Q_load=0.5)]
    Y = admittance(units, lines, buses)
    hand = np.array([[5 / 13 - 25j / 13, 5 / 26 + 20j / 13], [5 / 26 + 20j / 13, 5 / 52 - 45j / 26]])
    assert np.max(np.abs(Y - hand)) < 1e-14


def _random_bus_network(rng, n_bus=7, n_units=3):
    """A connected random network with loads, shunts, line charging and a few internal reactances."""
    buses = [Bus(b + 1, P_load=rng.uniform(0, 1), Q_load=rng.uniform(-0.2, 0.5), V_load=rng.uniform(0.95, 1.05),
                 G_shunt=rng.uniform(0, 0.05), B_shunt=rng.uniform(-0.1, 0.1)) for b in range(n_bus)]
    pairs = [(b, b + 1) for b in range(1, n_bus)] + [(1, n_bus), (2, 5)]
    lines = [Line(a, b, rng.uniform(0.005, 0.05), rng.uniform(0.05, 0.3), rng.uniform(0, 0.1)) for a, b in pairs]
    at = rng.choice(np.arange(1, n_bus + 1), n_units, replace=False)
    units = [Unit(4.0, 0.8, 1.0, 0.1, bus=int(k), X_int=x) for k, x in zip(at, (0.0, 0.1, 0.25), strict=True)]
    return units, lines, buses


def test_reduced_admittance_reproduces_the_currents_of_the_full_network(rng):
    """Fix random unit EMFs, solve the full nodal equations (zero injection at every bus) directly, and compare
    the currents the units inject with `Y_red @ E`.  The full matrix is assembled here from the incidence matrix
    `A^T diag(y) A + diag(y_shunt)`, independently of the stamping code."""
    units, lines, buses = _random_bus_network(rng)
    B = len(buses)
    internal = [k for k, u in enumerate(units) if u.X_int > 0]
    n_nodes = B + len(internal)
    series, rows = [], []
    for ln in lines:
        rows.append((ln.src - 1, ln.dst - 1))
        series.append(1 / complex(ln.R, ln.X))
    node_of_unit = []
    for k, u in enumerate(units):
        if u.X_int > 0:
            rows.append((B + internal.index(k), u.bus - 1))
            series.append(1 / complex(0, u.X_int))
            node_of_unit.append(B + internal.index(k))
        else:
            node_of_unit.append(u.bus - 1)
    A = np.zeros((len(rows), n_nodes))
    for r, (i, j) in enumerate(rows):
        A[r, i], A[r, j] = 1, -1
    shunt = np.zeros(n_nodes, complex)
    for b in buses:
        shunt[b.id - 1] += complex(b.P_load, -b.Q_load) / b.V_load ** 2 + complex(b.G_shunt, b.B_shunt)
    for ln in lines:
        shunt[ln.src - 1] += 1j * ln.B_half
        shunt[ln.dst - 1] += 1j * ln.B_half
    Y_full = A.T @ np.diag(series) @ A + np.diag(shunt)
    E = rng.uniform(0.9, 1.1, len(units)) * np.exp(1j * rng.uniform(-1, 1, len(units)))
    # unknowns: voltages of every node not a unit node; equations: zero injection there
    free = [i for i in range(n_nodes) if i not in node_of_unit]
    V = np.zeros(n_nodes, complex)
    V[node_of_unit] = E
    V[free] = np.linalg.solve(Y_full[np.ix_(free, free)], -Y_full[np.ix_(free, node_of_unit)] @ E)
    assert np.max(np.abs((Y_full @ V)[free])) < 1e-12
    I_units = (Y_full @ V)[node_of_unit]
    Y_red = admittance(units, lines, buses)
    assert np.max(np.abs(Y_red @ E - I_units)) < 1e-12


def test_kron_reduce_with_nothing_eliminated_is_the_submatrix(rng):
    Y = rng.normal(size=(4, 4)) + 1j * rng.normal(size=(4, 4))
    assert np.array_equal(kron_reduce(Y, [2, 0, 1, 3]), Y[np.ix_([2, 0, 1, 3], [2, 0, 1, 3])])


def test_three_bus_case_file_has_a_hurwitz_sep_at_the_power_balance(tmp_path):
    s = certroa.load_case(_write(tmp_path, THREE_BUS))
    assert s.n == 2 and np.all(s.eigenvalues.real < 0)
    assert [b["id"] for b in s.meta["buses"]] == [1, 2, 3]
    G, B = np.array(s.meta["Y"]["G"]), np.array(s.meta["Y"]["B"])
    E = np.array([u["E"] for u in s.meta["units"]])
    V = E * np.exp(1j * np.array(s.meta["sep_angles"]))
    Pe = (V * np.conj((G + 1j * B) @ V)).real
    acc = np.array([0.6, 0.4]) - Pe
    assert abs(acc[0] / 8 - acc[1] / 6) < 1e-10  # both units accelerate with the COI at the SEP


def _unit_form(extra="", with_buses=False):
    """Three units on a line network (the unit-to-unit form), or the same with explicit buses 1..3."""
    s = '[system]\nkind = "network"\n'
    if with_buses:
        s += "".join(f"[[system.bus]]\nid = {k}\n" for k in (1, 2, 3))
    for k, (H, D, P) in enumerate([(4, 0.8, 0.3), (3, 0.6, -0.1), (2, 0.4, 0.0)], 1):
        s += f"[[system.unit]]\nH = {H}\nD = {D}\nE = 1.0\nP = {P}\n" + (f"bus = {k}\n" if with_buses else "")
        s += extra + "\n" if k == 1 else ""
    lines = ((1, 2, 0.4), (2, 3, 0.5))
    return s + "".join(f"[[system.line]]\nfrom = {a}\nto = {b}\nR = 0.02\nX = {x}\n" for a, b, x in lines)


def test_buses_without_loads_reproduce_the_unit_to_unit_form(tmp_path, rng):
    unit_form = certroa.load_case(_write(tmp_path, _unit_form(), "a.toml"))
    bus_form = certroa.load_case(_write(tmp_path, _unit_form(with_buses=True), "b.toml"))
    assert "buses" in bus_form.meta and "buses" not in unit_form.meta
    X = rng.uniform(-0.8, 0.8, (20, 4))
    assert np.array_equal(unit_form.f(X), bus_form.f(X))


def test_internal_reactance_equals_an_explicit_series_line(tmp_path):
    """X_int = 0.1 on unit 1 of the unit-to-unit form is the same network as a bus 4 joined to bus 1 by X = 0.1
    with the unit on bus 4."""
    behind = certroa.load_case(_write(tmp_path, _unit_form("X_int = 0.1"), "a.toml"))
    units = [Unit(4, 0.8, 1.0, 0.3, bus=4), Unit(3, 0.6, 1.0, -0.1, bus=2), Unit(2, 0.4, 1.0, 0.0, bus=3)]
    lines = [Line(1, 2, 0.02, 0.4), Line(2, 3, 0.02, 0.5), Line(4, 1, 0.0, 0.1)]
    Y = admittance(units, lines, [Bus(k) for k in (1, 2, 3, 4)])
    assert np.max(np.abs(np.array(behind.meta["Y"]["G"]) + 1j * np.array(behind.meta["Y"]["B"]) - Y)) < 1e-12


def _bus_case(units, lines, buses):
    s = '[system]\nkind = "network"\n'
    for b in buses:
        s += "[[system.bus]]\n" + "\n".join(f"{k} = {v}" for k, v in b.items()) + "\n"
    for u in units:
        s += "[[system.unit]]\nH = 4\nD = 0.8\nE = 1.0\nP = 0.1\n" + "\n".join(f"{k} = {v}" for k, v in u.items())
        s += "\n"
    for a, b in lines:
        s += f"[[system.line]]\nfrom = {a}\nto = {b}\nR = 0.01\nX = 0.3\n"
    return s


BAD = {
    "unit on a missing bus": (_bus_case([{"bus": 1}, {"bus": 7}], [(1, 2)], [{"id": 1}, {"id": 2}]), CaseError,
                              "no \\[\\[system.bus\\]\\] has that id"),
    "two stiff units on one bus": (_bus_case([{"bus": 1}, {"bus": 1}], [(1, 2)], [{"id": 1}, {"id": 2}]),
                                   CaseError, "short circuit"),
    "bus key without buses": (_unit_form("bus = 1"), CaseError, "declares no buses"),
    "isolated load bus": (_bus_case([{"bus": 1}, {"bus": 2}], [(1, 2)], [{"id": 1}, {"id": 2},
                                                                         {"id": 3, "P_load": 0.5}]),
                          CaseError, "disconnected"),
    "line to a missing bus": (_bus_case([{"bus": 1}, {"bus": 2}], [(1, 9)], [{"id": 1}, {"id": 2}]), CaseError,
                              "names bus 9"),
    "duplicate bus id": (_bus_case([{"bus": 1}, {"bus": 2}], [(1, 2)], [{"id": 1}, {"id": 2}, {"id": 2}]),
                         CaseError, "unique"),
    "negative X_int": (_bus_case([{"bus": 1, "X_int": -0.1}, {"bus": 2}], [(1, 2)], [{"id": 1}, {"id": 2}]),
                       CaseError, "X_int"),
    "zero load voltage": (_bus_case([{"bus": 1}, {"bus": 2}], [(1, 2)], [{"id": 1}, {"id": 2, "V_load": 0}]),
                          CaseError, "V_load"),
    "unknown bus key": (_bus_case([{"bus": 1}, {"bus": 2}], [(1, 2)], [{"id": 1}, {"id": 2, "Pload": 1}]),
                        CaseError, "unknown key"),
    "unequal D/M with buses": (_bus_case([{"bus": 1, "X_int": 0.1}, {"bus": 2}], [(1, 2)],
                                         [{"id": 1}, {"id": 2}]).replace("D = 0.8", "D = 0.5", 1),
                               ModelError, "uniform ratio"),
}


@pytest.mark.parametrize("kind", sorted(BAD))
def test_bad_bus_network_raises_a_clear_error(tmp_path, kind):
    text, exc, words = BAD[kind]
    with pytest.raises(exc, match=words):
        certroa.load_case(_write(tmp_path, text))
