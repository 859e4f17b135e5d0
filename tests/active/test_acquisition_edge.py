"""Frontier batch with picks at the readout's edge from inside (`edge`, `band`; `certroa.active.acquisition`)."""

import numpy as np
import pytest

from certroa.active.acquisition import frontier_batch
from certroa.active.posterior import GPPosterior
from certroa.errors import ConfigError
from certroa.settings import ExpansionSettings

BETA, GAMMA, BAND = 3.0, 0.1, 1.0


def _posterior():
    """Exact GP of a bump `y = 1 - ||x||^2 / 0.36` (positive inside the disk of radius 0.6) from 60 states of the
    disk of radius 0.5: claimed near the data, unclaimed beyond them, with a band of small LCB margin between."""
    rng = np.random.default_rng(3)
    r = 0.5 * np.sqrt(rng.uniform(0, 1, 60))
    a = rng.uniform(0, 2 * np.pi, 60)
    X = np.c_[r * np.cos(a), r * np.sin(a)]
    y = 1 - (X**2).sum(1) / 0.36
    return GPPosterior.from_data(X, y, 0.5, 0.3, 1e-4)


def _band_of(post, Q):
    mu, sd = post.mean_std(Q)
    lcb = mu - BETA * sd
    return (lcb >= GAMMA) & (lcb < GAMMA + BAND * sd), lcb < GAMMA


def _batch(post, edge, seed=0, **kw):
    return frontier_batch(post, 8, 1.0, BETA, GAMMA, np.random.default_rng(seed), n_candidates=4000, level=0.0,
                          edge=edge, band=BAND, **kw)


def test_without_edge_no_query_is_claimed():
    post = _posterior()
    b = _batch(post, 0)
    in_band, outside = _band_of(post, b.queries)
    assert len(b.queries) == 8 and outside.all() and b.n_edge == 0


def test_edge_picks_lie_in_the_band_and_the_rest_outside():
    post = _posterior()
    b = _batch(post, 3)
    in_band, outside = _band_of(post, b.queries)
    assert len(b.queries) == 8 and b.n_edge == 3
    assert in_band.sum() == 3 and outside.sum() == 5  # the edge picks are claimed states within one sigma
    assert in_band[-3:].all()  # frontier picks first, then the edge's


def test_edge_leaves_the_stop_rule_uncertainty_and_the_frontier_count_alone():
    post = _posterior()
    a, b = _batch(post, 0), _batch(post, 3)
    assert a.max_J == b.max_J and a.n_candidates == b.n_candidates
    np.testing.assert_array_equal(a.queries[:5], b.queries[:5])  # the frontier picks do not move


def test_a_spent_pool_gives_its_picks_to_the_other():
    post = _posterior()
    # the frontier pool is emptied by excluding everything unclaimed: every pick must then come from the edge
    class Unclaimed:
        def contains(self, X):
            mu, sd = post.mean_std(X)
            return mu - BETA * sd < GAMMA

    b = _batch(post, 2, exclude=Unclaimed())
    in_band, outside = _band_of(post, b.queries)
    assert len(b.queries) == 8 and in_band.all() and b.max_J == 0.0
    # and with no edge share at all, an empty frontier pool gives no queries (the stop rule's `no_candidates`)
    assert len(_batch(post, 0, exclude=Unclaimed()).queries) == 0


def test_edge_share_is_a_checked_setting():
    assert ExpansionSettings().edge_share == ExpansionSettings.from_table({}).edge_share
    with pytest.raises(ConfigError):
        ExpansionSettings.from_table({"edge_share": 1.5})
    with pytest.raises(ConfigError):
        ExpansionSettings.from_table({"edge_band": 0.0})
