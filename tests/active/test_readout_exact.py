"""The readout's radial rule, piece by piece (issue #20 item 4, mutation gate).

`certify_points_radial` certifies the segment `[t_c x, x]` by bisection of the ray parameter: at depth k every
piece is a ball of radius `(1 - t_c) ||x|| / 2^(k+1)` centred at `x (t_c + (2j + 1)(1 - t_c) / 2^(k+1))`, along the
ray's direction, at most `max_depth + 1` levels.  A recorder posterior checks exactly that geometry on every call,
and that the `CentreBounds` hints handed to `cell_bounds` hold the posterior std at each centre (a hint that is
too narrow would let a cheap decision accept a piece the full bounds refuse).  The box `[-s, s]^n` is closed, the
cheap rule answers as the full one, and `bounding_box` is the hull of the box and the core's box.
"""

import numpy as np
import pytest

import certroa.active.readout as readout_module
from certroa.active import GPPosterior, LCBReadout, certify_points_radial
from certroa.regions import Ball

BETA, GAMMA = 1.0, 0.5
LS = np.array([0.08, 0.12])  # anisotropic: the scaled length per unit of a ray depends on its direction


@pytest.fixture(scope="module")
def post():
    rng = np.random.default_rng(0)
    P = rng.uniform(-0.7, 0.7, (900, 2))
    P = P[(np.linalg.norm(P, axis=1) <= 0.6) & (np.linalg.norm(P - [0.35, 0.0], axis=1) > 0.1)][:300]
    t = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    N = np.vstack([0.8 * np.stack([np.cos(t), np.sin(t)], 1), [[0.35, 0.0]]])  # a ring and one hole on the x1 axis
    X = np.vstack([P, N])
    return GPPosterior.from_data(X, np.r_[np.ones(len(P)), np.zeros(len(N))], 0.5, LS, 1e-4)


class Recorder:
    """A posterior recording every `cell_bounds` call: centres, radii, directions, hints, lower / upper bounds."""

    def __init__(self, post):
        self.post, self.calls = post, []

    def __getattr__(self, name):
        return getattr(self.post, name)

    def cell_bounds(self, C, r, beta, basis=None, **kw):
        out = self.post.cell_bounds(C, r, beta, basis=basis, **kw)
        self.calls.append(dict(C=np.array(C), r=np.broadcast_to(np.asarray(r, float), (len(C),)).copy(),
                               d=np.asarray(basis)[..., 0].copy(), hints=kw.get("hints"), lo=out[0], hi=out[1]))
        return out


def states(m=60, seed=1):
    """Random states at radii 0.15 .. 0.62, and states behind the hole at (0.35, 0)."""
    rng = np.random.default_rng(seed)
    a = np.r_[rng.uniform(0, 2 * np.pi, m), np.linspace(-0.15, 0.15, 11)]
    r = np.r_[rng.uniform(0.15, 0.62, m), np.full(11, 0.52)]
    return r[:, None] * np.stack([np.cos(a), np.sin(a)], 1)


CORE = Ball(0.1, 2, name="core")  # the rule reads only its membership


@pytest.mark.parametrize("depth", [2, 5])
def test_pieces_tile_each_segment_at_every_depth(post, depth):
    X = states()
    rec = Recorder(post)
    ok = certify_points_radial(rec, CORE, X, 1.0, BETA, GAMMA, max_depth=depth)
    t_c = readout_module.core_exit(CORE, X)[0]
    norms = np.linalg.norm(X, axis=1)
    rays = X / norms[:, None]
    assert 1 <= len(rec.calls) == depth + 1  # some pieces are still undecided at the last depth
    for k, call in enumerate(rec.calls):
        i = np.argmin(np.linalg.norm(call["d"][:, None] - rays[None], axis=2), axis=1)  # the state of each piece
        np.testing.assert_allclose(call["d"], rays[i], rtol=0, atol=1e-15)
        np.testing.assert_allclose(call["r"], (1 - t_c[i]) * norms[i] / 2 ** (k + 1), rtol=1e-13)
        s = np.einsum("ij,ij->i", call["C"], rays[i]) / norms[i]  # the ray parameter of each centre
        np.testing.assert_allclose(call["C"], s[:, None] * X[i], rtol=0, atol=1e-14)
        j = (s - t_c[i]) / (1 - t_c[i]) * 2 ** (k + 1)  # odd integers 1, 3, ..., 2^(k+1) - 1
        np.testing.assert_allclose(j, np.round(j), atol=1e-9)
        assert np.all(np.round(j) % 2 == 1) and np.all((j > 0) & (j < 2 ** (k + 1)))
    last = rec.calls[-1]
    undecided = (last["lo"] < GAMMA) & (last["hi"] >= GAMMA)
    refused = np.argmin(np.linalg.norm(last["d"][undecided][:, None] - rays[None], axis=2), axis=1)
    assert refused.size and not ok[refused].any()  # a piece still undecided at max_depth refuses its state
    # an accepted state: its certified pieces (lo >= gamma) tile the whole segment, none of its pieces is below gamma
    length = np.zeros(len(X))
    below = np.zeros(len(X), bool)
    for call in rec.calls:
        i = np.argmin(np.linalg.norm(call["d"][:, None] - rays[None], axis=2), axis=1)
        np.add.at(length, i[call["lo"] >= GAMMA], 2 * call["r"][call["lo"] >= GAMMA])
        below[i[call["hi"] < GAMMA]] = True
    np.testing.assert_allclose(length[ok], (1 - t_c[ok]) * norms[ok], rtol=1e-12)
    assert not below[ok].any()
    assert below.sum() >= (3 if depth == 5 else 0)  # at depth 5 pieces behind the hole are proven below gamma
    assert ok.sum() >= 5


@pytest.mark.parametrize("scale", [1.0, 4.0, 25.0])
def test_hints_hold_the_posterior_std_at_every_centre(post, scale):
    """Also on the posterior scaled by 4 and 25 (states and lengthscales): segments longer than 1, where a hint
    widened by `(b - a) / ||x||` instead of `(b - a) ||x||` misses sigma."""
    if scale != 1.0:
        post = GPPosterior.from_data(scale * post.X, post.y, 0.5, scale * LS, 1e-4)
    rec = Recorder(post)
    core = Ball(0.1 * scale, 2)
    certify_points_radial(rec, core, scale * states(), scale, BETA, GAMMA, max_depth=8)
    checked = 0
    for call in rec.calls:
        h = call["hints"]
        assert h is not None and len(h.sd_lo) == len(call["C"])
        sd = post.mean_std(call["C"])[1]
        assert np.all(h.sd_lo <= sd + 1e-9) and np.all(sd <= h.sd_hi + 1e-9)
        checked += len(sd)
    assert checked > 200


def test_cheap_decisions_answer_as_the_full_bounds(post):
    g = np.linspace(-0.7, 0.7, 15)
    X = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    X = X[~CORE.contains(X)]
    cheap = certify_points_radial(post, CORE, X, 1.0, BETA, GAMMA, max_depth=6)
    full = certify_points_radial(post, CORE, X, 1.0, BETA, GAMMA, max_depth=6, cheap=False)
    np.testing.assert_array_equal(cheap, full)
    assert 20 < cheap.sum() < len(X) - 20


def test_the_search_box_is_closed(post):
    X = states()
    ok = certify_points_radial(post, CORE, X, 1.0, BETA, GAMMA)
    x = X[ok][np.argmax(np.abs(X[ok]).max(axis=1))]
    s = float(np.abs(x).max())  # x lies on the face of [-s, s]^2
    assert certify_points_radial(post, CORE, x[None], s, BETA, GAMMA)[0]
    assert not certify_points_radial(post, CORE, x[None], np.nextafter(s, 0.0), BETA, GAMMA)[0]
    ro = LCBReadout(post, CORE, s, BETA, GAMMA)
    assert ro.contains(x[None])[0] and ro.max_depth == 14 and isinstance(ro.max_depth, int)


def test_bounding_box_is_the_hull_of_box_and_core(post):
    for centre, want_lo, want_hi in (([1.25, 0.0], [-1.0, -1.0], [1.75, 1.0]),
                                     ([-1.25, 0.0], [-1.75, -1.0], [1.0, 1.0])):
        lo, hi = LCBReadout(post, Ball(0.5, 2, center=centre), 1.0, BETA, GAMMA, name="hull").bounding_box()
        np.testing.assert_allclose(lo, want_lo, rtol=0, atol=1e-12)
        np.testing.assert_allclose(hi, want_hi, rtol=0, atol=1e-12)
    assert LCBReadout(post, CORE, 1.0, BETA, GAMMA, name="hull").name == "hull"

    class Unbounded(Ball):
        def bounding_box(self):
            return None

    assert LCBReadout(post, Unbounded(0.1, 2), 1.0, BETA, GAMMA).bounding_box() is None
