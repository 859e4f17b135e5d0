"""python-control interop: `to_nlsys` of a case and of a generic system, `from_nlsys` of a user's nlsys (traced by
CasADi), the round trip, and the clear errors for what cannot be traced."""

import math

import control
import numpy as np
import pytest

import certroa
from certroa.errors import ModelError
from certroa.interop.control import from_nlsys, to_nlsys
from certroa.systems.case_file import from_dict


def pendulum(c=0.5):
    return control.nlsys(lambda t, x, u, p: np.array([x[1], -p["a"] * np.sin(x[0]) - c * x[1] + u[0]]), None,
                         states=2, inputs=1, outputs=2, params={"a": 1.0}, name="pendulum")


@pytest.mark.parametrize("case", ["case2", "generic"])
def test_to_nlsys_has_the_same_field_and_linearisation(case):
    system = certroa.load_case("case2") if case == "case2" else from_dict(
        {"name": "g", "system": {"kind": "generic", "equations": ["x2", "-sin(x1) - 0.3*x2 + 0.1*x1**2"]}})
    sys = to_nlsys(system)
    assert (sys.nstates, sys.ninputs, sys.noutputs) == (system.n, 0, system.n)
    X = np.random.default_rng(0).uniform(-0.5, 0.5, (20, system.n))
    F = np.array([sys.dynamics(0.0, x, np.zeros(0)) for x in X])
    assert np.array_equal(F, system.f(X))
    lin = control.linearize(sys, np.zeros(system.n), np.zeros(0))
    assert np.allclose(lin.A, system.A, atol=1e-6)
    resp = control.input_output_response(sys, np.linspace(0, 1, 11), 0, X[0])  # python-control simulates it
    assert resp.states.shape == (system.n, 11)


def test_round_trip_gives_the_same_vector_field():
    system = certroa.load_case("case2")
    back = from_nlsys(to_nlsys(system))
    X = np.random.default_rng(1).uniform(-0.8, 0.8, (200, system.n))
    assert np.array_equal(back.f(X), system.f(X))


def test_from_nlsys_traces_a_users_update_function():
    system = from_nlsys(pendulum(), params={"a": 2.0})
    assert system.n == 2 and system.meta["source"] == "python-control nlsys"
    X = np.random.default_rng(2).uniform(-1, 1, (50, 2))
    want = np.column_stack([X[:, 1], -2.0 * np.sin(X[:, 0]) - 0.5 * X[:, 1]])
    assert np.allclose(system.f(X), want, rtol=0, atol=1e-15)
    lo, hi = system.f_interval(X - 0.01, X + 0.01)  # the traced expression has rigorous bounds too
    assert np.all(lo <= want) and np.all(want <= hi)
    assert np.max(system.eigenvalues.real) < 0


def test_an_equilibrium_off_the_origin_is_shifted():
    sys = control.nlsys(lambda t, x, u, p: np.array([x[1], -np.sin(x[0] - 0.4) - 0.5 * x[1]]), None, states=2,
                        inputs=0, outputs=2)
    with pytest.raises(ModelError, match="not an equilibrium"):
        from_nlsys(sys)
    assert np.allclose(from_nlsys(sys, equilibrium=[0.4, 0.0]).f(np.zeros((1, 2))), 0.0)


@pytest.mark.parametrize(("updfcn", "why"), [
    (lambda t, x, u, p: [x[1], -math.sin(x[0]) - x[1]], "CasADi cannot trace"),
    (lambda t, x, u, p: [x[1], -x[0] - x[1] if x[0] > 0 else -x[0]], "CasADi cannot trace"),
    (lambda t, x, u, p: [x[1], -x[0] - x[1] + np.sin(t)], "depends on t"),
    (lambda t, x, u, p: [x[1]], "1 values for 2 states"),
])
def test_what_cannot_be_traced_is_said(updfcn, why):
    with pytest.raises(ModelError, match=why):
        from_nlsys(control.nlsys(updfcn, None, states=2, inputs=0, outputs=2))


def test_discrete_time_is_refused():
    sys = control.nlsys(lambda t, x, u, p: 0.5 * x, None, states=1, inputs=0, outputs=1, dt=0.1)
    with pytest.raises(ModelError, match="discrete-time"):
        from_nlsys(sys)
