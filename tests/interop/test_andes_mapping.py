"""The swing-equation mapping between certroa and ANDES, checked without ANDES (numpy only)."""

import sys

import numpy as np
import pytest
from conftest import CASES, load

from certroa.errors import DependencyError, ModelError
from certroa.interop.andes import SwingScale, grid_data, machine_states, reduced_states
from certroa.systems.network import Line, Unit, admittance, recover_full_state


def _andes_rhs(grid, scale, delta, dw):
    """ANDES' GENCLS equations in ANDES time tau (package docstring): d delta/dtau, d dw/dtau."""
    DA, M = scale.andes_damping(grid.D), grid.M
    if grid.kind == "smib":
        Pe = grid.E[0] * grid.v_inf / grid.lines[0][3] * np.sin(delta)
    else:
        units = [Unit(H=h, D=d, E=e, P=p, G_shunt=g, B_shunt=b)
                 for h, d, e, p, g, b in zip(grid.H, grid.D, grid.E, grid.P, grid.G_shunt, grid.B_shunt,
                                                 strict=True)]
        Y = admittance(units, [Line(i + 1, j + 1, R, X, Bh) for i, j, R, X, Bh in grid.lines])
        V = grid.E * np.exp(1j * delta)
        Pe = (V * np.conj(Y @ V)).real
    return 2 * np.pi * scale.fn * dw, (grid.P - Pe - DA * dw) / M


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("fn", [60.0, 50.0])
def test_andes_equations_are_certroas_on_the_mapped_clock(name, fn):
    # d/dt reduced_states(delta(tau), dw(tau)) with t = kappa tau must be certroa's vector field f(x)
    system, scale = load(name), SwingScale(fn)
    grid = grid_data(system)
    X = np.random.default_rng(1).uniform(-0.7, 0.7, (8, system.n))
    delta, dw = machine_states(grid, scale, X)
    if grid.kind == "network":
        delta, dw = delta + 0.3, dw - 0.01  # any common angle and speed: the COI frame removes them
    e = 1e-6
    ddelta, ddw = zip(*(_andes_rhs(grid, scale, a, b) for a, b in zip(delta, dw, strict=True)), strict=True)
    plus = reduced_states(grid, scale, delta + e * np.array(ddelta), dw + e * np.array(ddw))
    minus = reduced_states(grid, scale, delta - e * np.array(ddelta), dw - e * np.array(ddw))
    dX_dt = (plus - minus) / (2 * e) / scale.kappa
    np.testing.assert_allclose(dX_dt, system.f(X), atol=1e-6)


@pytest.mark.parametrize("name", CASES)
def test_machine_states_round_trip(name):
    system, scale = load(name), SwingScale()
    grid = grid_data(system)
    X = np.random.default_rng(2).uniform(-1, 1, (16, system.n))
    delta, dw = machine_states(grid, scale, X)
    np.testing.assert_allclose(reduced_states(grid, scale, delta, dw), X, atol=1e-13)
    if grid.kind == "network":  # COI angle and speed of the ANDES start are zero; unit N as certroa recovers it
        np.testing.assert_allclose(delta @ grid.M, 0, atol=1e-12)
        np.testing.assert_allclose(dw @ grid.M, 0, atol=1e-12)
        dd, nu = recover_full_state(system, X)
        np.testing.assert_allclose(delta, grid.sep + dd, atol=1e-14)
        np.testing.assert_allclose(dw * scale.kappa, nu, atol=1e-14)


def test_grid_data_of_the_paper_cases():
    g1 = grid_data(load("case1"))
    assert g1.kind == "smib" and g1.N == 1 and g1.n_buses == 2
    assert g1.lines[0][3] == pytest.approx(1 / 2.5) and g1.P[0] == 2.0 and g1.M[0] == 1.0
    assert g1.Pe_sep[0] == pytest.approx(2.0)  # at the SEP the electrical power is the setpoint
    g3 = grid_data(load("case3"))
    assert g3.N == 4 and len(g3.lines) == 3 and np.allclose(g3.D / g3.M, 0.1)
    gu = grid_data(load("user"))
    assert gu.G_shunt[2] == 0.1 and gu.lines[0][4] == 0.02
    assert SwingScale(60.0).kappa == pytest.approx(np.sqrt(120 * np.pi))


def test_generic_case_is_refused():
    import casadi as ca

    from certroa.systems.generic import generic

    s = generic(lambda x: ca.vertcat(x[1], -ca.sin(x[0]) - 0.5 * x[1]), 2, name="pendulum")
    with pytest.raises(ModelError, match="network or SMIB"):
        grid_data(s)


def test_missing_andes_names_the_extra(monkeypatch):
    from certroa.interop.andes.build import import_andes

    monkeypatch.setitem(sys.modules, "andes", None)  # `import andes` now raises ImportError
    with pytest.raises(DependencyError, match=r"pip install 'certroa\[andes\]'"):
        import_andes()
