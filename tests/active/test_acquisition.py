"""The frontier batch's candidate set: outside the pointwise readout only, or on both sides (`frontier_side`)."""

import numpy as np

from certroa.active.acquisition import frontier_batch
from certroa.active.posterior import GPPosterior


def _posterior():
    # 1-D-like data in 2-D: strong positive evidence at the origin, a sparse positive point at x1 = 0.6
    X = np.array([[0.0, 0.0], [0.05, 0.0], [-0.05, 0.0], [0.0, 0.05], [0.6, 0.0]])
    y = np.array([1.0, 1.0, 1.0, 1.0, 0.6])
    return GPPosterior.from_data(X, y, 1.0, [0.3, 0.3], 1e-4)


def test_outside_batch_never_queries_where_the_pointwise_readout_already_holds():
    post = _posterior()
    beta, gamma = 1.0, 0.1
    b = frontier_batch(post, 5, 1.0, beta, gamma, np.random.default_rng(0), n_candidates=4000, level=0.0)
    mu, sd = post.mean_std(b.queries)
    assert len(b.queries) == 5
    assert np.all(mu > 0) and np.all(mu - beta * sd < gamma)


def test_both_sides_batch_can_query_states_the_readout_claims():
    post = _posterior()
    beta, gamma = 1.0, 0.1
    rng = np.random.default_rng(0)
    b = frontier_batch(post, 40, 1.0, beta, gamma, rng, n_candidates=4000, level=0.0, inside=True)
    mu, sd = post.mean_std(b.queries)
    assert np.all(mu > 0)
    assert np.any(mu - beta * sd >= gamma)  # some picks lie inside the pointwise readout
    assert b.n_candidates > frontier_batch(post, 40, 1.0, beta, gamma, np.random.default_rng(0),
                                           n_candidates=4000, level=0.0).n_candidates
