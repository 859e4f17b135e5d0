"""The readout's cheap decisions (issue #15): same answers as the full rule, and every bound still rigorous.

`certify_points_radial(..., cheap=True)` (the default) decides most segment pieces from intervals of sigma and of
the gradient's posterior std carried from the state and from each piece's parent (`CentreBounds.widen`), without
the `O(M^2)` part of their bounds; `cheap=False` computes every piece in full (the rule as it was).
"""

import numpy as np
import pytest

from certroa.active import GPPosterior, certify_points_radial
from certroa.active.cell_bounds import CentreBounds, lcb_cell_bounds, round_off
from certroa.regions import Ball

BETA, GAMMA = 3.0, 0.1
LS = np.array([0.3, 0.5, 0.4])


def _posterior(n, kind, seed=0, m=400):
    """Stable inside a wobbly ball of radius ~0.6, a signed target in [-1, 1] like the entry-time scale."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (m, n))
    rad = 0.6 + 0.1 * np.sin(3 * np.arctan2(X[:, 1], X[:, 0]))
    y = np.tanh(4 * (rad - np.linalg.norm(X, axis=1)))
    ls = LS[:n]
    if kind == "exact":
        return GPPosterior.from_data(X, y, 0.5, ls, 1e-4)
    return GPPosterior.from_sparse(X, y, X[::3], 0.5, ls, 1e-4)


@pytest.mark.parametrize("n,kind", [(2, "sparse"), (3, "exact"), (3, "sparse")])
def test_cheap_rule_gives_the_full_rules_answers(n, kind):
    post = _posterior(n, kind)
    core = Ball(0.15, n, name="core")
    X = np.random.default_rng(5).uniform(-0.9, 0.9, (1500, n))
    X = X[~core.contains(X)]
    cheap = certify_points_radial(post, core, X, 1.0, BETA, GAMMA)
    full = certify_points_radial(post, core, X, 1.0, BETA, GAMMA, cheap=False)
    assert 100 <= full.sum() <= len(X) - 100  # a real boundary runs through the sample
    np.testing.assert_array_equal(cheap, full)


def _sampled_lcb(post, C, U, r, rng, k=300):
    """LCB at `k` points of each segment `[c - r u, c + r u]`."""
    t = rng.uniform(-1, 1, (len(C), k, 1))
    pts = C[:, None] + t * r[:, None, None] * U[:, None]
    return post.lcb(pts.reshape(-1, C.shape[1]), BETA).reshape(len(C), k)


def test_hinted_bounds_are_rigorous_and_decide_like_the_full_ones():
    """Cells on rays near reference states whose std is known: the looser bounds of cheaply decided cells still
    enclose the sampled LCB, and every cell is decided (accept / refuse / split) as the full bounds decide it."""
    rng = np.random.default_rng(1)
    post = _posterior(3, "sparse")
    m = 400
    U = rng.standard_normal((m, 3))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    ref = rng.uniform(-0.7, 0.7, (m, 3))
    d = rng.uniform(0.0, 0.1, m)  # the cell centre lies d further along the ray
    C, r = ref + d[:, None] * U, rng.uniform(0.002, 0.05, m)
    stretch = np.linalg.norm(U / post.lengthscales, axis=1)
    _, sd = post.mean_std(ref)
    hints = CentreBounds.around(sd, round_off(post), post.outputscale).widen(d * stretch, post.outputscale)
    lo, hi = lcb_cell_bounds(post, C, r, BETA, basis=U[:, :, None], gamma=GAMMA, hints=hints)
    flo, fhi = lcb_cell_bounds(post, C, r, BETA, basis=U[:, :, None])
    vals = _sampled_lcb(post, C, U, r, rng)
    assert np.all(vals >= lo[:, None]) and np.all(vals <= hi[:, None])
    assert np.all(lo <= flo + 1e-12) and np.all(hi >= fhi - 1e-12)  # never tighter than the full bounds
    decision = lambda lo, hi: np.where(hi < GAMMA, -1, np.where(lo >= GAMMA, 1, 0))  # noqa: E731
    np.testing.assert_array_equal(decision(lo, hi), decision(flo, fhi))
    assert np.mean(lo < flo - 1e-9) > 0.2  # many cells were decided cheaply (looser bounds)


def test_widened_intervals_hold_the_posterior_std_and_gradient_std():
    """`CentreBounds.widen` from exactly computed centres holds sigma and s at states a distance d along the ray
    (s taken from the full bounds' `info`)."""
    rng = np.random.default_rng(2)
    post = _posterior(3, "exact")
    m = 300
    U = rng.standard_normal((m, 3))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    A = rng.uniform(-0.8, 0.8, (m, 3))
    d = rng.uniform(0.0, 0.3, m)
    B = A + d[:, None] * U
    stretch = np.linalg.norm(U / post.lengthscales, axis=1)
    ia = lcb_cell_bounds(post, A, 1e-3, BETA, basis=U[:, :, None], info=True)[2]
    ib = lcb_cell_bounds(post, B, 1e-3, BETA, basis=U[:, :, None], info=True)[2]
    w = ia.widen(d * stretch, post.outputscale)
    sd_b = 0.5 * (ib.sd_lo + ib.sd_hi)
    sl_b = 0.5 * (ib.sl_lo + ib.sl_hi)
    assert np.all((w.sd_lo <= sd_b) & (sd_b <= w.sd_hi))
    assert np.all((w.sl_lo <= sl_b) & (sl_b <= w.sl_hi))
    assert np.mean(w.sd_hi - w.sd_lo) < 0.5 * np.sqrt(post.outputscale)  # and the intervals are not vacuous
