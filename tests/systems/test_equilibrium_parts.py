"""The parts of the equilibrium proof the shipped cases do not reach (issue #20, mutation survivors of
equilibrium.py): the Krawczyk operator on a box where Df varies (the shipped boxes are so small that Df is constant
to round-off), the acceptance rule `K(X)` in the interior of X on both sides, the inflation rounds, and the errors.

The acceptance and round logic is exercised by replacing the Krawczyk operator with a scripted one (fault
injection): the rule must refuse a K that touches or leaves X, retry after a failed round, and stop on a non-finite
K."""

import re
from fractions import Fraction

import casadi as ca
import numpy as np
import pytest

import certroa.systems.equilibrium as eq
from certroa.errors import ModelError
from certroa.systems.generic import from_equations
from certroa.systems.interval import Interval
from certroa.systems.system import System, symbols

HINT = ("write the vector field in SEP-shifted coordinates (x = 0 must be an equilibrium: solve f(x) = 0 and "
        "shift), or check the parameters")
HINT_RE = re.escape(HINT)


@pytest.mark.parametrize("xt", [(0.02, -0.3), (0.2, 0.05)], ids=["corner", "inside"])
def test_krawczyk_operator_encloses_x_minus_Y_f_over_a_wide_box(xt):
    """Mean-value form: for every x in X, `x - Y f(x) = x~ - Y f(x~) + (I - Y Df(xi)) (x - x~)` lies in K(X).
    On a box of width 0.2-0.4, Df changes by O(1), so a point Jacobian, a point `X - x~` or a sign error leaves
    some of the 2500 sampled values outside (x~ at a corner: `X - x~` has one sign; inside: both)."""
    s = from_equations(["-x1 + x1**2 + 0.5*x1*x2", "-2*x2 + x1**2 - x2**2"], name="curved")
    lo, hi = np.array([0.02, -0.3]), np.array([0.25, 0.1])
    xt = np.array(xt)
    Y = np.linalg.inv(s.jacobian(xt[None])[0])
    K = eq._krawczyk(s, Y, xt, lo, hi)
    g = np.linspace(0, 1, 50)
    X = lo + (hi - lo) * np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    G = X - s.f(X) @ Y.T
    tol = 1e-14
    assert np.all(G >= K.lo - tol) and np.all(G <= K.hi + tol)


def _scripted(monkeypatch, answers):
    """Replace the Krawczyk operator: call k returns `answers[min(k, last)](lo, hi)`; returns the call log."""
    calls = []

    def fake(system, Y, xt, lo, hi):
        calls.append((lo.copy(), hi.copy()))
        return answers[min(len(calls), len(answers)) - 1](lo, hi)

    monkeypatch.setattr(eq, "_krawczyk", fake)
    return calls


@pytest.fixture(scope="module")
def linear():
    return from_equations(["-x1", "-x2"], name="linear2")  # x~ = 0, f(x~) = 0: the first box is 1e-300 wide


def test_a_failed_round_inflates_the_box_and_the_next_one_is_proven(linear, monkeypatch):
    Kfix = Interval(np.array([-2e-12, -2e-12]), np.array([8e-12, 8e-12]))
    calls = _scripted(monkeypatch, [lambda lo, hi: Kfix])
    box = eq.enclose_equilibrium(linear)
    assert len(calls) == 2 and box.rounds == 2
    assert np.all(calls[0][1] <= 1e-299)                      # round 1: the 1e-300 box, K not inside
    assert np.all(calls[1][0] < -2e-12) and np.all(calls[1][1] > 8e-12)   # round 2 holds K strictly
    assert np.array_equal(box.lo, Kfix.lo) and np.array_equal(box.hi, Kfix.hi)
    assert np.array_equal(box.center, np.zeros(2))
    assert Fraction(box.radius) ** 2 >= 2 * Fraction(8e-12) ** 2 and box.radius <= 1.2e-11
    with pytest.raises(ModelError, match=rf"linear2: could not prove an equilibrium within 1e-13 of the origin "
                                         rf"\(interval Krawczyk test failed; \|f\(0\)\| = 0\); {HINT_RE}"):
        eq.enclose_equilibrium(linear, max_radius=1e-13)      # proven, but farther out than allowed


@pytest.mark.parametrize("which", ["lower end on X", "upper end on X", "upper end outside"])
def test_K_must_lie_in_the_interior_of_X_on_both_sides(linear, monkeypatch, which):
    def touching(lo, hi):
        mid = 0.5 * (lo + hi)
        return {"lower end on X": Interval(lo, mid), "upper end on X": Interval(mid, hi),
                "upper end outside": Interval(mid, 2 * hi + 1e-300)}[which]

    calls = _scripted(monkeypatch, [touching])
    with pytest.raises(ModelError, match=rf"could not prove an equilibrium within 1e-06 .*; {HINT_RE}"):
        eq.enclose_equilibrium(linear, rounds=5)
    assert len(calls) == 5


def test_a_non_finite_K_stops_the_rounds(linear, monkeypatch):
    calls = _scripted(monkeypatch, [lambda lo, hi: Interval(np.array([-1e-12, -1e-12]), np.array([np.inf, 1e-12]))])
    with pytest.raises(ModelError, match="interval Krawczyk test failed"):
        eq.enclose_equilibrium(linear)
    assert len(calls) == 1


def test_no_equilibrium_messages_say_why_and_what_to_do():
    s = from_equations(["-x1 + 1e9*x1**2 + 5e-10", "-x2"], name="no_equilibrium")
    with pytest.raises(ModelError, match=rf"^no_equilibrium: no equilibrium found within 1e-06 of the origin "
                                         rf"\(\|f\(0\)\| = 5e-10\); {HINT_RE}$"):
        eq.enclose_equilibrium(s)
    shifted = from_equations(["-(x1 - 1e-10)", "-x2"], name="shifted")  # Newton finds it, but beyond 1e-11
    with pytest.raises(ModelError, match=r"^shifted: no equilibrium found within 1e-11 of the origin"):
        eq.enclose_equilibrium(shifted, max_radius=1e-11)
    box = eq.enclose_equilibrium(shifted)
    assert box.center[0] == 1e-10 and box.lo[0] <= 1e-10 <= box.hi[0] and box.rounds == 1


@pytest.mark.parametrize("name", ["singular", "nan_jacobian"])
def test_a_singular_or_undefined_jacobian_is_a_model_error(name):
    """Newton's solve fails (singular Df(0)) or gives NaN (Df(0) undefined: d/dx sqrt(x1^2 + x2^2)); either way
    no box, a ModelError with the hint."""
    x = symbols(2)
    f = {"singular": ca.vertcat(x[0] ** 2, -x[1]),
         "nan_jacobian": ca.vertcat(-x[0] + ca.sqrt(x[0] ** 2 + x[1] ** 2), -x[1])}[name]
    s = System(x, f, name, check_equilibrium=False)
    with np.errstate(all="ignore"), pytest.raises(ModelError, match=rf"^{name}: no equilibrium found within 1e-06"):
        eq.enclose_equilibrium(s)
