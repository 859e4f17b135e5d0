"""The window tree's proven cells as one target (`tiling.py`): a hull straddling proven neighbours is accepted, one
reaching an unproven cell or the window's edge is refused, every accepted hull lies in the union of the boxes (the
boxes' own membership rule), and a flow region that chains through the tiling is sound (oracle) and re-proven by
`certroa recheck`."""

from __future__ import annotations

import numpy as np
import pytest

from certroa.certificates import sep_neighbourhood
from certroa.certificates.flow import FlowSettings, certify_flow
from certroa.certificates.flow import cells as cl
from certroa.certificates.flow.box_index import BoxIndex
from certroa.certificates.flow.tiling import TilingTarget, window_tiling
from certroa.certificates.recheck import recheck
from certroa.oracle import SimulationOracle
from certroa.systems import load_case
from certroa.systems.interval import Interval


def tree(n, w, grid, levels, keep, seed):
    """Cells of a window tree after `levels` rounds of splitting a random half of the cells; a random share
    `keep` of all cells (of every level) is 'proven'."""
    rng = np.random.default_rng(seed)
    c = cl.window_cells(n, w, grid)
    out = [c]
    for _ in range(levels):
        c = cl.children(c.take(np.flatnonzero(rng.random(c.m) < 0.5)))
        out.append(c)
    allc = cl.Cells.concat(out, n)
    return allc.take(np.flatnonzero(rng.random(allc.m) < keep))


def test_a_hull_across_proven_neighbours_is_inside_and_one_touching_a_gap_is_not():
    w = 0.8
    c = cl.children(cl.window_cells(2, w, 2))           # 4 x 4 cells of pitch 0.4
    lo, hi = c.lo, c.hi
    t = TilingTarget(lo[:2], hi[:2], w, 4)               # two cells of the first parent, side by side
    assert t.registered == 2
    u_lo, u_hi = lo[:2].min(0), hi[:2].max(0)
    mid = 0.5 * (u_lo + u_hi)
    across = Interval(mid[None] - 0.1, mid[None] + 0.1)
    assert BoxIndex(lo[:2], hi[:2]).find(across.lo, across.hi)[0] == -1   # in no single box
    assert t.inside(None, across)[0]
    beyond = Interval(u_lo[None] + 0.01, u_hi[None] + 0.01)
    assert not t.inside(None, beyond)[0]
    edge = Interval(np.array([[-w, -w]]), np.array([[-w + 0.1, -w + 0.1]]))
    full = TilingTarget(lo, hi, w, 4)
    assert full.inside(None, Interval(edge.lo + 1e-3, edge.hi))[0]
    assert not full.inside(None, Interval(edge.lo - 1e-9, edge.hi))[0]      # leaves the window
    assert not full.inside(None, Interval(np.full((1, 2), np.nan), np.full((1, 2), np.nan)))[0]


@pytest.mark.parametrize("n,seed", [(2, 0), (3, 1), (4, 2)])
def test_every_accepted_hull_lies_in_the_union_of_the_boxes(n, seed):
    w, grid, levels = 0.8, 2, 3
    proven = tree(n, w, grid, levels, 0.6, seed)
    t = TilingTarget(proven.lo, proven.hi, w, grid * 2 ** levels)
    idx = BoxIndex(proven.lo, proven.hi)
    rng = np.random.default_rng(seed + 10)
    c = rng.uniform(-w, w, (4000, n))
    r = rng.uniform(0, 0.3, (4000, n)) * rng.random((4000, 1))
    H = Interval(c - r, c + r)
    ok = t.inside(None, H)
    assert 20 < ok.sum() < 4000                           # the test has hulls on both sides
    k = np.flatnonzero(ok)
    bits = np.array(np.meshgrid(*[(0, 1)] * n)).reshape(n, -1).T.astype(bool)       # the 2^n corners
    corners = np.where(bits[None], H.hi[k][:, None], H.lo[k][:, None]).reshape(-1, n)
    inner = rng.uniform(np.repeat(H.lo[k], 20, 0), np.repeat(H.hi[k], 20, 0))
    assert idx.contains_points(corners).all() and idx.contains_points(inner).all()


def test_no_tiling_without_window_boxes_or_above_the_memory_cap():
    s = FlowSettings(window=0.8, box_grid=4, box_depth=2)
    c = cl.window_cells(2, 0.8, 4)
    assert window_tiling(c.lo, c.hi, np.full(c.m, cl.SLICE), s) is None
    assert window_tiling(c.lo, c.hi, c.family, s) is not None
    big = cl.window_cells(6, 0.8, 1)
    assert window_tiling(big.lo, big.hi, big.family, s.replace(box_depth=4)) is None   # 64^6 cells


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    case = tmp_path_factory.mktemp("case") / "pendulum.toml"
    case.write_text('[system]\nkind = "generic"\nequations = ["x2", "-sin(x1) - 0.5*x2"]\n\n[evaluation]\n'
                    'window = 1.5\n')
    return load_case(case)


def test_a_window_tree_chaining_through_the_tiling_is_sound_and_rechecked(pendulum):
    K = sep_neighbourhood(pendulum)
    s = FlowSettings(t_max=20.0, width_limit=1.0, domain=6.0, box_grid=4, box_depth=3, max_boxes=1500)
    region = certify_flow(pendulum, K, s, slices=None, box=True, progress=False)
    assert region.evidence["stats"]["entered_tiling"] > 0 and region.n_boxes > 20
    lo, hi = region.boxes["lo"], region.boxes["hi"]
    rng = np.random.default_rng(3)
    k = rng.integers(0, lo.shape[0], 3000)
    labels = SimulationOracle(pendulum).label(rng.uniform(lo[k], hi[k]), safe_region=K).labels
    assert np.all(labels == 1)
    out = recheck(region, pendulum)
    assert out.status == "verified", out.reason


def test_a_negative_margin_is_caught(monkeypatch):
    """Mutation: with the index margin turned into a shrink of half a cell, hulls poking into unproven cells pass;
    the union check above sees it."""
    import certroa.certificates.flow.tiling as tl

    monkeypatch.setattr(tl, "MARGIN", -0.45)
    n, w = 2, 0.8
    proven = tree(n, w, 2, 3, 0.6, 0)
    t = tl.TilingTarget(proven.lo, proven.hi, w, 16)
    idx = BoxIndex(proven.lo, proven.hi)
    rng = np.random.default_rng(5)
    c = rng.uniform(-w, w, (4000, n))
    r = rng.uniform(0, 0.3, (4000, n)) * rng.random((4000, 1))
    H = Interval(c - r, c + r)
    ok = np.flatnonzero(t.inside(None, H))
    escaped = [k for k in ok if not idx.contains_points(np.vstack([H.lo[k], H.hi[k]])).all()]
    assert escaped


def test_only_aligned_boxes_inside_the_window_are_registered():
    """Pitch 0.1 (w = 0.8, 16 cells): a box 3.5 cells wide, or one reaching past the window, is left out (a hull in
    the half cell it covers is refused); corners within ALIGN of the grid count; all 256 cells of a full tiling
    count, the window's edges included."""
    w, N = 0.8, 16
    half = TilingTarget(np.array([[-0.8, -0.8]]), np.array([[-0.45, -0.4]]), w, N)
    assert half.registered == 0
    assert not half.inside(None, Interval(np.array([[-0.75, -0.75]]), np.array([[-0.72, -0.72]])))[0]
    near = TilingTarget(np.array([[-0.8, -0.8]]), np.array([[-0.4 + 1e-9, -0.4]]), w, N)   # 1e-8 cells off
    assert near.registered == 1 and near.inside(None, Interval(np.array([[-0.75, -0.75]]),
                                                               np.array([[-0.42, -0.42]])))[0]
    past = TilingTarget(np.array([[-0.9, -0.8], [0.7, 0.7]]), np.array([[-0.7, -0.7], [0.9, 0.8]]), w, N)
    assert past.registered == 0
    c = cl.children(cl.children(cl.window_cells(2, w, 4)))
    assert TilingTarget(c.lo, c.hi, w, N).registered == c.m == 256


def test_a_hull_one_nanometre_past_any_face_of_a_block_is_refused():
    """A 3 x 2 block of proven cells inside a larger unproven grid: the block shrunk by 1e-5 cells is inside, the
    same hull pushed 1e-9 past any one of its four faces is not (the index margins point outward on both ends);
    with every cell proven a hull 1e-9 past the window's upper edge is refused too."""
    w, N = 0.8, 16
    d = 2 * w / N
    lo, hi = np.array([-0.3, 0.1]), np.array([0.0, 0.3])
    grid = [(a, b) for a in range(5, 8) for b in range(9, 11)]
    blo = np.array([[-w + a * d, -w + b * d] for a, b in grid])
    t = TilingTarget(blo, blo + d, w, N)
    assert t.registered == 6
    inset = 1e-5 * d
    H = Interval((lo + inset)[None], (hi - inset)[None])
    assert t.inside(None, H)[0]
    for axis in range(2):
        out_lo, out_hi = H.lo.copy(), H.hi.copy()
        out_lo[0, axis] = lo[axis] - 1e-9
        assert not t.inside(None, Interval(out_lo, H.hi))[0]
        out_hi[0, axis] = hi[axis] + 1e-9
        assert not t.inside(None, Interval(H.lo, out_hi))[0]
    c = cl.children(cl.children(cl.window_cells(2, w, 4)))
    full = TilingTarget(c.lo, c.hi, w, N)
    top = np.array([[w - 0.05, w - 0.05]])
    assert full.inside(None, Interval(top, top + 0.05 - inset))[0]
    assert not full.inside(None, Interval(top, top + np.array([[0.05 + 1e-9, 0.0]])))[0]
    assert not full.inside(None, Interval(top, top + np.array([[0.0, 0.05 + 1e-9]])))[0]


def test_grid_size_name_and_empty_targets():
    """`window_tiling` uses the window tree's finest grid `box_grid 2^box_depth` (depth 3: 32 cells per axis, every
    cell of a depth-3 tree registered), the name "tiling"; a target without boxes holds nothing; `inside` is bool."""
    s = FlowSettings(window=0.8, box_grid=4, box_depth=3)
    c = cl.window_cells(2, 0.8, 4)
    for _ in range(3):
        c = cl.children(c)
    t = window_tiling(c.lo, c.hi, c.family, s)
    assert t.N == 32 and t.registered == c.m == 1024 and t.name == "tiling"
    assert TilingTarget(c.lo[:1], c.hi[:1], 0.8, 32).name == "tiling"
    H = Interval(np.array([[-0.5, -0.5]]), np.array([[-0.4, -0.4]]))
    got = t.inside(None, H)
    assert got.dtype == bool and got[0]
    empty = TilingTarget(np.zeros((0, 2)), np.zeros((0, 2)), 0.8, 32)
    assert empty.inside(None, H).tolist() == [False]
