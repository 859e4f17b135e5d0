"""UGFS pieces against hand-computed cases (paper eqs. fitness, rankweight, bandwidth; projection, diversity)."""

import numpy as np

from certroa.active import ExpansionSettings, bandwidth, information, project_radial, rank_weights, select_diverse
from certroa.active.ugfs import frontier_search


def test_information_is_sigma_where_mu_above_half():
    mu = np.array([0.4, 0.5, 0.51, 0.9])
    sigma = np.array([0.3, 0.3, 0.2, 0.1])
    np.testing.assert_array_equal(information(mu, sigma), [0.0, 0.0, 0.2, 0.1])


def test_rank_weights_hand_computed():
    # N_a = 5, q = 0.2 -> q N_a = 1: w_l proportional to exp(-(l - 1)^2 / 2)
    expect = np.exp(-np.array([0.0, 1.0, 4.0, 9.0, 16.0]) / 2)
    np.testing.assert_allclose(rank_weights(5, 0.2), expect / expect.sum(), rtol=1e-14)
    p = rank_weights(50, 0.1)  # paper preset: the top 10 ranks carry ~95% of the mass
    assert abs(p.sum() - 1) < 1e-14 and np.all(np.diff(p) < 0)
    assert 0.94 < p[:10].sum() < 0.96


def test_bandwidth_hand_computed():
    A = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, -1.0]])
    # guide 0: sum_l |x_l - x_0| = (4, 3); / (N_a - 1) = (2, 1.5); * xi
    np.testing.assert_allclose(bandwidth(A, 0, 0.5), [1.0, 0.75])
    # guide 2: (|0-3| + |1-3|, |0+1| + |2+1|) = (5, 4) / 2 * 0.85
    np.testing.assert_allclose(bandwidth(A, 2, 0.85), [2.125, 1.7])


def test_radial_projection_onto_box():
    X = np.array([[2.0, 1.0], [0.5, -0.3], [-3.0, 3.0], [0.0, -1.5]])
    P = project_radial(X, 1.0)
    np.testing.assert_allclose(P, [[1.0, 0.5], [0.5, -0.3], [-1.0, 1.0], [0.0, -1.0]])
    # a projected point keeps its direction
    assert abs(P[0, 0] * X[0, 1] - P[0, 1] * X[0, 0]) < 1e-15


def test_diverse_selection_descending_with_min_distance():
    X = np.array([[0.0], [0.1], [0.2], [0.5], [0.55]])
    J = np.array([0.9, 0.8, 0.7, 0.6, 0.65])
    np.testing.assert_array_equal(select_diverse(X, J, 3, 0.15), [0, 2, 4])
    np.testing.assert_array_equal(select_diverse(X, J, 5, 0.15), [0, 2, 4])  # 0.5 is 0.05 from 0.55
    np.testing.assert_array_equal(select_diverse(X, J, 3, 0.15, avoid=np.array([[0.45]])), [0, 2])


def test_frontier_search_targets_the_uncertain_ring():
    # analytic surrogate: mu > 1/2 inside radius 0.5, sigma peaks on the circle of radius 0.4
    def predict(X):
        r = np.linalg.norm(X, axis=1)
        return 1 / (1 + np.exp(20 * (r - 0.5))), 0.3 * np.exp(-((r - 0.4) ** 2) / 0.005)

    st = ExpansionSettings(iterations=15, batch=8)
    rng = np.random.default_rng(3)
    res = frontier_search(predict, rng.uniform(-1, 1, (500, 2)), 1.0, st, rng)
    assert len(res.queries) == 8
    r = np.linalg.norm(res.queries, axis=1)
    assert np.all(np.abs(r - 0.4) < 0.1)
    assert np.all(res.J_queries >= st.eps_sigma) and np.all(np.diff(res.J_queries) <= 0)
    d = np.linalg.norm(res.queries[:, None] - res.queries[None], axis=-1) + np.eye(8)
    assert d.min() >= st.d_div
    assert res.max_J >= res.J_queries[0] and res.max_J > 0.29
