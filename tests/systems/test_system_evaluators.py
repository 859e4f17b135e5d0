"""`System`'s interval evaluators against closed-form derivatives (issue #20, mutation gate of system.py): a cubic
field whose Jacobian and Hessian entries all differ, so a wrong index order, row order or reshape is seen; the box
and state checks at the boundary; the pickled state a worker proves with."""

import pickle

import casadi as ca
import numpy as np
import pytest

from certroa.errors import ModelError
from certroa.systems.generic import from_equations, generic
from certroa.systems.system import System, symbols

EQS = ["-x1 + x1*x2*x3", "-2*x2 + x1**2*x3", "-3*x3 + x2**3"]


@pytest.fixture(scope="module")
def cubic():
    return from_equations(EQS, name="cubic3")


def _jac(x):
    x1, x2, x3 = x
    return np.array([[-1 + x2 * x3, x1 * x3, x1 * x2], [2 * x1 * x3, -2.0, x1 * x1], [0.0, 3 * x2 * x2, -3.0]])


def _hess(x):
    """`[i, j, l] = d^2 f_i / dx_j dx_l`, by hand."""
    x1, x2, x3 = x
    return np.array([[[0, x3, x2], [x3, 0, x1], [x2, x1, 0]],
                     [[2 * x3, 0, 2 * x1], [0, 0, 0], [2 * x1, 0, 0]],
                     [[0, 0, 0], [0, 6 * x2, 0], [0, 0, 0]]], dtype=float)


def test_point_boxes_enclose_the_closed_form_derivatives(cubic):
    """At a point box (dyadic numbers: every value exact) the enclosures are the hand-written Df and D2f, entry
    by entry, in the documented layout `[k, i, j] = d f_i / d x_j`, `[k, i, j, l] = d^2 f_i / dx_j dx_l`."""
    P = np.array([[0.5, -1.25, 2.0], [1.5, 0.75, -0.5]])
    jlo, jhi = cubic.jacobian_interval(P, P)
    hlo, hhi = cubic.hessian_interval(P, P)
    flo, fhi = cubic.f_interval(P, P)
    assert jlo.shape == (2, 3, 3) and hlo.shape == (2, 3, 3, 3) and flo.shape == (2, 3)
    for k, x in enumerate(P):
        f = np.array([-x[0] + x[0] * x[1] * x[2], -2 * x[1] + x[0] ** 2 * x[2], -3 * x[2] + x[1] ** 3])
        assert np.all(flo[k] <= f) and np.all(f <= fhi[k]) and np.allclose(flo[k], f, rtol=1e-15, atol=0)
        assert np.all(jlo[k] <= _jac(x)) and np.all(_jac(x) <= jhi[k]) and np.allclose(jhi[k], _jac(x), atol=1e-15)
        assert np.all(hlo[k] <= _hess(x)) and np.all(_hess(x) <= hhi[k])
        assert np.allclose(hlo[k], _hess(x), atol=1e-15) and np.allclose(hhi[k], _hess(x), atol=1e-15)
    assert np.array_equal(cubic.hessian(P)[1], _hess(P[1])) and np.array_equal(cubic.jacobian(P)[0], _jac(P[0]))


def test_box_enclosures_hold_at_sampled_points(cubic):
    rng = np.random.default_rng(11)
    lo = rng.uniform(-1, 1, (6, 3))
    hi = lo + rng.uniform(0, 0.5, (6, 3))
    jlo, jhi = cubic.jacobian_interval(lo, hi)
    hlo, hhi = cubic.hessian_interval(lo, hi)
    for k in range(6):
        for x in rng.uniform(lo[k], hi[k], (40, 3)):
            assert np.all(jlo[k] <= _jac(x)) and np.all(_jac(x) <= jhi[k])
            assert np.all(hlo[k] <= _hess(x)) and np.all(_hess(x) <= hhi[k])


def test_boxes_and_states_are_checked_at_the_boundary(cubic):
    lo = np.zeros((1, 3))
    assert cubic.f_interval(lo, lo)[0].shape == (1, 3)                  # lo == hi is a box
    assert cubic.f_interval(np.zeros(3), np.ones(3))[0].shape == (1, 3)  # one (n,) box
    msg = r"^box bounds must have equal shapes and lo <= hi elementwise$"
    with pytest.raises(ModelError, match=msg):
        cubic.jacobian_interval(np.array([[0.0, 0.1, 0.0]]), np.array([[0.0, 0.0, 0.0]]))
    with pytest.raises(ModelError, match=msg):
        cubic.f_interval(np.zeros((2, 3)), np.zeros((1, 3)))
    assert cubic.f(np.zeros((3, 3))).shape == (3, 3)                    # m = n rows stay rows
    big = np.array([[2**40, 0, 1]])                                      # integer states are read as float64
    assert np.array_equal(cubic.f(big), cubic.f(big.astype(float))) and cubic.f(big)[0, 1] == 2.0**80
    with pytest.raises(ModelError, match=r"cubic3: expected an \(m, 3\) array of states, got shape \(2, 2\)"):
        cubic.f(np.zeros((2, 2)))


def test_a_pickled_system_proves_with_the_parents_numbers(cubic):
    back = pickle.loads(pickle.dumps(cubic))
    X = np.array([[0.5, -1.25, 2.0]])
    assert back.fingerprint == cubic.fingerprint and np.array_equal(back.A, cubic.A)
    assert np.array_equal(back.f(X), cubic.f(X)) and np.array_equal(back.hessian(X), cubic.hessian(X))
    for a, b in zip(back.jacobian_interval(X, X + 0.5), cubic.jacobian_interval(X, X + 0.5), strict=True):
        assert np.array_equal(a, b)
    assert back.n == 3 and back.name == "cubic3" and back.identity() == cubic.identity()


def test_identity_and_settings_of_a_new_system(tmp_path):
    """Built here (a module fixture's construction is not seen by the tests that only use it)."""
    import hashlib

    from certroa.systems.case_file import load_case

    s = from_equations(EQS, name="cubic3")
    assert s.identity() == {"fingerprint": s.fingerprint, "name": "cubic3", "n": 3, "case": None}
    assert s.settings.evaluation is s.evaluation and s.case_source is None
    text = '[system]\nkind = "generic"\nequations = ["-x1", "-2*x2"]\n'
    (tmp_path / "two.toml").write_text(text)
    case = load_case(tmp_path / "two.toml").identity()["case"]
    assert case["sha256"] == hashlib.sha256(text.encode()).hexdigest() and case["text"] == text


def test_equilibrium_box_is_a_copy_and_the_rates_are_the_linearisation(cubic):
    lo, hi = cubic.equilibrium_box
    lo[:] = 5.0
    assert np.all(cubic.equilibrium_box[0] <= 0) and np.all(cubic.equilibrium_box[1] >= 0)
    assert cubic.slowest_decay_rate == 1.0 and sorted(cubic.eigenvalues.real) == [-3.0, -2.0, -1.0]
    assert np.array_equal(cubic.A, np.diag([-1.0, -2.0, -3.0]))


def test_fields_without_the_needed_derivatives_or_sep_are_refused():
    x = symbols(2)
    assert [str(v) for v in ca.vertsplit(symbols(3))] == ["x1", "x2", "x3"]
    with pytest.raises(ModelError, match=r"vector field has shape \(3, 1\), expected \(2, 1\)"):
        System(x, ca.vertcat(-x[0], -x[1], x[0]), "bad")
    with pytest.raises(ModelError, match=r"^names: give one state name and one unit per state \(2\)$"):
        System(x, -x, "names", state_names=["a"])
    with pytest.raises(ModelError, match="one state name and one unit per state"):
        System(x, -x, "units", state_units=["s"])
    with pytest.raises(ModelError, match=r"^offset: the origin is not an equilibrium \(\|f\(0\)\| = 2e-09\); write the "
                                         r"vector field in SEP-shifted coordinates$"):
        System(x, ca.vertcat(-x[0] + 2e-9, -x[1]), "offset")
    assert System(x, ca.vertcat(-x[0] + 5e-10, -x[1]), "near", check_equilibrium=True).n == 2
    with pytest.raises(ModelError, match=r"^marginal: the equilibrium is not asymptotically stable \(linearisation "
                                         r"eigenvalues \[-1\.234568, 0\.0\]\); certroa needs a Hurwitz Jacobian at "
                                         r"the SEP \(check damping and operating point\)$"):
        System(x, ca.vertcat(-1.2345678 * x[0], 0.5 * x[0] ** 2 + 0 * x[1]), "marginal")  # eigenvalue 0
    smooth = generic(lambda z: ca.vertcat(-z[0], -z[1] + 0.1 * z[0] ** 2), 2)
    kinked = generic(lambda z: ca.vertcat(-z[0], -z[1] + 0.1 * ca.fabs(z[0])), 2)
    assert smooth.twice_differentiable and not kinked.twice_differentiable
    assert smooth.state_names == ["x1", "x2"] and smooth.state_units == ["", ""]
