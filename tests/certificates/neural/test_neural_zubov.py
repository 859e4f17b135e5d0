"""Zubov training (`neural/zubov.py`): trajectory costs against the exact quadratic cost of a linear system, and
the fit of `W = 1 - exp(-V)` to the oracle's trajectory targets improving under training."""

import numpy as np
import pytest

from certroa.certificates.neural import NeuralCandidate, NeuralSettings
from certroa.certificates.neural.zubov import ZubovTrainer, face_minimum, trajectory_costs, zubov_data
from certroa.certificates.sep_neighbourhood import lyapunov_matrix
from certroa.errors import ConfigError
from certroa.oracle import SimulationOracle


class _Linear:
    """x' = A x: J(x0) = int ||x||^2 dt = x0^T L x0 with A^T L + L A = -I exactly."""

    def __init__(self, A):
        self.A, self.n = np.asarray(A, float), len(A)

    def f(self, X):
        return X @ self.A.T


class _Escaping(_Linear):
    """Hurwitz at 0, but `+ x ||x||^2` drives states with ||x|| > ~1 off to infinity."""

    def f(self, X):
        return X @ self.A.T + X * np.sum(X * X, 1, keepdims=True)


def test_trajectory_costs_match_the_exact_cost_of_a_linear_system(rng):
    system = _Linear([[0.0, 1.0], [-2.0, -0.7]])
    X = rng.uniform(-1, 1, (50, 2))
    J = trajectory_costs(system, X, dt=0.01, t_max=200.0, rho_max=10.0)
    L = lyapunov_matrix(system.A, np.eye(2))
    exact = np.einsum("mi,ij,mj->m", X, L, X)
    assert np.allclose(J, exact, rtol=1e-3, atol=1e-6)
    # a trajectory that leaves rho_max, or one not settled by t_max, has no cost
    far = 3.0 * X[:5] / np.linalg.norm(X[:5], axis=1, keepdims=True)
    assert np.all(np.isinf(trajectory_costs(_Escaping([[-0.5, 0.0], [0.0, -0.5]]), far, dt=0.01, t_max=100.0,
                                            rho_max=10.0)))
    assert np.all(np.isinf(trajectory_costs(system, X[:5], dt=0.01, t_max=0.05, rho_max=10.0)))


def test_zubov_training_fits_the_trajectory_targets(cases):
    system = cases["case1"]
    s = NeuralSettings.from_system(system, training="zubov", R=1.0, widths=(8, 8), zubov_trajectories=300,
                                   zubov_collocation=512, warm_steps=100, steps=300, seed=0)
    data = zubov_data(system, s, s.R, np.random.default_rng(0), SimulationOracle(system))
    stable = data.labels == 1
    assert stable.any() and (~stable).any() and np.all(data.W[~stable] == 1.0)
    assert np.all((data.W[np.isfinite(data.J)] >= 0) & (data.W[np.isfinite(data.J)] < 1))
    t = ZubovTrainer(system, s, lyapunov_matrix(system.A, np.eye(2)), progress=False, data=data)

    def rms():
        keep = np.isfinite(data.W)
        V = NeuralCandidate(t.net.arrays()).value(data.X[keep])
        return float(np.sqrt(np.mean((1 - np.exp(-V) - data.W[keep]) ** 2)))

    before = rms()
    t.train()
    assert rms() < 0.7 * before
    cand = NeuralCandidate(t.net.arrays())
    c = t.first_level(cand)
    assert 0 < c <= face_minimum(cand, s.R, np.random.default_rng(1)) * 1.01
    with pytest.raises(ConfigError):
        NeuralSettings(training="zubov", zubov_level_quantile=2.0)
