"""The three evaluators of one CasADi graph agree; exact derivatives match finite differences."""

import casadi as ca
import numpy as np
import pytest
import torch

from certroa.systems.tape import Tape


def test_numpy_torch_casadi_agree(case, rng):
    X = rng.uniform(-1.0, 1.0, (200, case.n))
    f_np = case.f(X)
    f_t = case.f_torch(torch.tensor(X)).numpy()
    F = ca.Function("f", [case.x_sym], [case.f_expr])
    f_ca = np.asarray(F.map(X.shape[0])(X.T)).T
    assert np.max(np.abs(f_np - f_ca)) < 1e-12
    assert np.max(np.abs(f_t - f_ca)) < 1e-12


def test_torch_evaluator_is_differentiable(case, rng):
    X = torch.tensor(rng.uniform(-0.5, 0.5, (7, case.n)), requires_grad=True)
    case.f_torch(X)[:, -1].sum().backward()
    J = case.jacobian(X.detach().numpy())
    assert np.allclose(X.grad.numpy(), J[:, -1, :], atol=1e-12)


def test_jacobian_matches_central_differences(case, rng):
    X = rng.uniform(-0.8, 0.8, (20, case.n))
    h = 1e-6
    J = case.jacobian(X)
    for j in range(case.n):
        e = np.zeros(case.n)
        e[j] = h
        fd = (case.f(X + e) - case.f(X - e)) / (2 * h)
        assert np.max(np.abs(fd - J[:, :, j])) < 1e-8


def test_hessian_matches_differences_of_jacobian(case, rng):
    X = rng.uniform(-0.8, 0.8, (10, case.n))
    h = 1e-6
    H = case.hessian(X)
    for j in range(case.n):
        e = np.zeros(case.n)
        e[j] = h
        fd = (case.jacobian(X + e) - case.jacobian(X - e)) / (2 * h)
        assert np.max(np.abs(fd - H[:, :, :, j])) < 1e-7


def test_f_vanishes_at_the_sep(case):
    assert np.max(np.abs(case.f(np.zeros((1, case.n))))) < 1e-10


def test_tape_handles_constant_outputs_and_matrices():
    x = ca.vertcat(ca.SX.sym("a"), ca.SX.sym("b"))
    expr = ca.vertcat(ca.horzcat(x[0] * x[1], 3.0), ca.horzcat(ca.sin(x[0]), x[1] ** 2))
    t = Tape(x, expr)
    X = np.array([[0.3, -2.0], [1.0, 0.5]])
    out = t.numpy(X)
    assert out.shape == (2, 2, 2)
    expected = np.array([[[0.3 * -2.0, 3.0], [np.sin(0.3), 4.0]], [[0.5, 3.0], [np.sin(1.0), 0.25]]])
    assert np.allclose(out, expected, atol=1e-15)


def test_fabs_field_has_rigorous_first_derivatives_and_no_second():
    # f = -x + 0.5 |x|: Lipschitz, kinked at 0.  The Jacobian enclosure must hold the Clarke Jacobian
    # (slopes -1.5 and -0.5 on a box straddling the kink); second derivatives must be refused, not zero
    import casadi as ca

    from certroa.certificates import QuadraticCandidate
    from certroa.errors import ModelError
    from certroa.systems import generic

    s = generic(lambda x: ca.vertcat(-x[0] + 0.5 * ca.fabs(x[0]), -x[1]), 2, name="kinked")
    assert not s.twice_differentiable
    lo, hi = s.jacobian_interval(np.array([[-0.1, 0.0]]), np.array([[0.1, 0.1]]))
    assert lo[0, 0, 0] <= -1.5 and hi[0, 0, 0] >= -0.5
    with pytest.raises(ModelError, match="not twice differentiable"):
        s.hessian_interval(np.array([[-0.1, 0.0]]), np.array([[0.1, 0.1]]))
    # the quadratic candidate's Lie bound falls back to its first-order forms (still rigorous)
    cand = QuadraticCandidate(np.eye(2))
    blo, bhi = np.array([[0.2, 0.2]]), np.array([[0.3, 0.3]])
    X = np.random.default_rng(0).uniform(blo, bhi, (500, 2))
    assert cand.lie(s, X).max() <= cand.lie_upper(s, blo, bhi)[0]
    with pytest.raises(ModelError, match="discontinuous"):  # refused when built (the SEP check needs Df)
        generic(lambda x: ca.vertcat(-x[0] - 0.1 * ca.sign(x[0]), -x[1]), 2, name="discontinuous")
