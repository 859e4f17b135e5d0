"""`certify_flow` (`certify.py`) on a system whose region of attraction and flow are known in closed form, and its
splitting and slice rules by hand.

The spiral `x' = (|x|^2 - 1) x + J x` is, in polar coordinates, `r' = (r^2 - 1) r`, `theta' = 1`: the ROA of the
origin is the open unit disk (the circle r = 1 is an unstable limit cycle), and with `u = r^2`,
`1 / u(t) = 1 - (1 - 1 / u0) e^(2t)`, `theta(t) = theta0 + t`.  A box lies in the disk iff its four corners do
(the disk is convex), so "every proven box lies in the ROA" is checked exactly; a proven box's sampled states,
moved by the exact flow to the box's entry time, lie in its target (K, or a box of an earlier round)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from certroa.certificates import sep_neighbourhood
from certroa.certificates.flow import FlowSettings, certify_flow
from certroa.certificates.flow import cells as cl
from certroa.certificates.flow.box_index import BoxIndex
from certroa.certificates.flow.certify import _slices, _split
from certroa.errors import ConfigError
from certroa.systems import generic

SETTINGS = FlowSettings(window=1.2, grid=4, max_depth=1, box_grid=4, box_depth=2, point_width=0.02, point_depth=2,
                        t_max=12.0, width_limit=0.5, domain=3.0, max_boxes=400, probe=False)
POINTS = np.array([[0.0, 0.95], [1.03, 0.0]])            # inside the disk, and just outside it


def spiral_field(x):
    s = x[0] ** 2 + x[1] ** 2
    return ca.vertcat((s - 1.0) * x[0] - x[1], (s - 1.0) * x[1] + x[0])


def exact_flow(X, t):
    """`phi(t, x)` for the rows of X `(m, 2)` and times t `(m,)` (module docstring; t below the blow-up time)."""
    u0 = np.sum(X ** 2, axis=1)
    u = 1.0 / (1.0 - (1.0 - 1.0 / u0) * np.exp(2.0 * t))
    th = np.arctan2(X[:, 1], X[:, 0]) + t
    return np.sqrt(u)[:, None] * np.stack([np.cos(th), np.sin(th)], axis=1)


@pytest.fixture(scope="module")
def spiral():
    return generic(spiral_field, 2, name="spiral")


@pytest.fixture(scope="module")
def region(spiral):
    K = sep_neighbourhood(spiral)
    return certify_flow(spiral, K, SETTINGS, slices=[(0, 1)], points=POINTS, box=True, progress=False)


def test_every_proven_box_lies_in_the_exact_region_of_attraction(region):
    lo, hi = region.boxes["lo"], region.boxes["hi"]
    assert region.kind == "verified" and region.n_boxes > 20
    fam = region.boxes["family"]
    assert {cl.SLICE, cl.POINT, cl.WINDOW} <= set(fam.tolist())
    for X in (lo, hi, np.stack([lo[:, 0], hi[:, 1]], 1), np.stack([hi[:, 0], lo[:, 1]], 1)):
        assert np.all(np.sum(X ** 2, axis=1) < 1.0)
    # the window tree's root cells that reach past the circle are never proven, nor anything around (1.03, 0)
    assert not region.contains(np.array([[1.03, 0.0], [0.0, -1.01], [0.75, 0.75]])).any()
    assert region.contains(POINTS[:1])[0]


def test_each_box_entered_its_target_at_its_entry_time(region):
    """Sampled states of each box, moved by the exact flow to the box's `t_entry`, lie in K (target 0) or in a box
    of an earlier round (target 1, the chain and the tiling); first-round boxes never name the chain."""
    b = region.boxes
    names = region.evidence["targets"]
    assert names == [region.core.name, "chain"] and set(b["target"].tolist()) == {0, 1}
    assert np.all(b["depth"][b["target"] == 1] >= 1) and np.all(b["t_entry"] > 0)
    rng = np.random.default_rng(0)
    for k in range(region.n_boxes):
        X = rng.uniform(b["lo"][k], b["hi"][k], (6, 2))
        Y = exact_flow(X, np.full(6, b["t_entry"][k]))
        if b["target"][k] == 0:
            assert region.core.contains(Y).all()
        else:
            earlier = b["depth"] < b["depth"][k]
            assert BoxIndex(b["lo"][earlier], b["hi"][earlier]).contains_points(Y).all()
    assert np.all(b["depth"] <= np.array([SETTINGS.max_depth, SETTINGS.point_depth, SETTINGS.box_depth])[b["family"]])


def test_evidence_counts_every_box_and_round(region, spiral):
    ev, st = region.evidence, region.evidence["stats"]
    assert ev["settings"] == SETTINGS.resolve(spiral).to_dict() and ev["window"] == 1.2
    assert ev["slices"] == [[0, 1]] and ev["points"] == 2 and ev["box"] is True
    assert ev["families"] == list(cl.FAMILIES) and ev["step"] == "SecondOrderStep"
    assert ev["K"] == {"name": region.core.name, "type": region.core.type_name,
                       "evidence_keys": sorted(region.core.evidence)}
    assert ev["method"] == "flow: validated Taylor/Lohner integration into K" and region.name == "flow"
    assert ev["tape_backend"] in ("c", "numpy")
    assert sum(st["reasons"].values()) == st["integrated"] <= SETTINGS.max_boxes
    assert st["proven"] == region.n_boxes + st["proven_at_t0_in_chain"] and st["skipped_by_probe"] == 0
    assert st["rounds"] == len(ev["history"]) == 1 + SETTINGS.box_depth and st["box_steps"] > st["integrated"]
    assert ev["history"][-1] == {"round": st["rounds"] - 1, "integrated": st["integrated"], "boxes": region.n_boxes}
    assert 0 < st["entered_tiling"] < region.n_boxes
    assert region.proof.claim["n_boxes"] == region.n_boxes


def test_no_cells_make_no_rounds_and_empty_boxes(spiral):
    """No slices, points or window tree: no round runs; the region is K with empty box arrays of the usual shapes."""
    K = sep_neighbourhood(spiral)
    region = certify_flow(spiral, K, SETTINGS, slices=None, progress=False)
    assert region.n_boxes == 0 and region.evidence["stats"]["rounds"] == 0 and region.evidence["history"] == []
    assert region.boxes["lo"].shape == region.boxes["hi"].shape == (0, 2)
    for key in ("t_entry", "width", "target", "family", "depth"):
        assert region.boxes[key].shape == (0,), key
    X = np.array([[0.0, 0.0], [0.9, 0.0]])
    np.testing.assert_array_equal(region.contains(X), K.contains(X))


def test_budget_stops_inside_a_round_and_the_executor_changes_nothing(spiral):
    from concurrent.futures import ThreadPoolExecutor

    K = sep_neighbourhood(spiral)
    s = SETTINGS.replace(max_boxes=20, probe=True)
    R = certify_flow(spiral, K, s, slices=None, box=True, progress=False)
    st = R.evidence["stats"]
    # round 0: the 12 roots whose centre's float flow reaches K (the 4 corner cells lie outside the disk); round 1:
    # the budget's last 8 go to the children whose probe flows reach K soonest, and those 8 all enter
    assert [h["integrated"] for h in R.evidence["history"]] == [12, 20] and st["rounds"] == 2
    assert st["integrated"] == 20 and st["skipped_by_probe"] == 4 + 16 and R.n_boxes == st["proven"] == 8
    with ThreadPoolExecutor(2) as ex:
        other = certify_flow(spiral, K, s.replace(chunk=5), slices=None, box=True, progress=False, executor=ex)
    for key in ("lo", "hi", "t_entry", "width", "target", "depth"):
        assert np.array_equal(other.boxes[key], R.boxes[key])
    assert other.evidence["stats"] == st


def cells_for_split():
    """Five cells in R^3: a window cell, a slice cell (axes 0, 1), a point cell, a window cell at its depth limit,
    and a window cell with axis 0 halved to its limit already."""
    lo = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -0.1], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    hi = np.array([[1.0, 2.0, 4.0], [1.0, 1.0, 0.1], [1.5, 1.5, 1.5], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]])
    split = np.array([[1, 1, 1], [1, 1, 0], [0, 0, 0], [1, 1, 1], [1, 1, 1]], bool)
    fam = np.array([cl.WINDOW, cl.SLICE, cl.POINT, cl.WINDOW, cl.WINDOW])
    depth = np.array([0, 0, 0, 2, 1])
    level = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0], [2, 2, 2], [2, 0, 0]])
    return cl.Cells(lo, hi, depth, fam, split, level)


MAX_DEPTH = np.array([1, 1, 2])                                     # slice, point, window


def test_split_all_makes_every_child_of_the_failed_cells_below_their_depth():
    c = cells_for_split()
    failed = np.array([True, True, True, True, False])
    kids, owner = _split(c, failed, np.ones((5, 3)), MAX_DEPTH, "all")
    assert list(owner) == [0] * 8 + [1] * 4 + [2]
    assert np.array_equal(np.bincount(owner), [8, 4, 1])
    for p in range(3):
        k = kids.take(np.flatnonzero(owner == p))
        assert np.all(k.lo >= c.lo[p]) and np.all(k.hi <= c.hi[p]) and np.all(k.depth == c.depth[p] + 1)
        assert np.all(k.family == c.family[p])
        if p < 2:                                                     # the children tile the parent
            assert np.isclose(np.prod(k.hi - k.lo, axis=1).sum(), np.prod(c.hi[p] - c.lo[p]))
    point = kids.take([12])
    assert np.allclose(point.lo, [1.125] * 3) and np.allclose(point.hi, [1.375] * 3)


def test_split_stretch_halves_the_longest_splittable_image():
    c = cells_for_split()
    failed = np.array([True, True, True, True, True])
    stretch = np.array([[1.0, 5.0, 2.0], [1.0, 0.5, 9.0], [1.0, 1.0, 1.0], [9.0, 9.0, 9.0], [9.0, 1.0, 3.0]])
    kids, owner = _split(c, failed, stretch, MAX_DEPTH, "stretch")
    # cell 0: axis 1; cell 1: axis 0 (axis 2 is not a slice axis); cell 3: every axis at its limit, not split;
    # cell 4: axis 0 at its limit, so axis 2; the point cell: its one child, last (owner: the parent's index)
    assert list(owner) == [0, 0, 1, 1, 4, 4, 2]
    assert np.array_equal(kids.hi[0], [1.0, 1.0, 4.0]) and np.array_equal(kids.lo[1], [0.0, 1.0, 0.0])
    assert np.array_equal(kids.hi[2], [0.5, 1.0, 0.1]) and np.array_equal(kids.lo[3], [0.5, 0.0, -0.1])
    assert np.array_equal(kids.hi[4], [1.0, 1.0, 0.5]) and np.array_equal(kids.lo[5], [0.0, 0.0, 0.5])
    assert np.array_equal(kids.level[0], [0, 1, 0]) and np.array_equal(kids.level[4], [2, 0, 1])
    assert np.allclose(kids.lo[6], [1.125] * 3) and list(kids.depth) == [1, 1, 1, 1, 2, 2, 1]
    none, own = _split(c, np.zeros(5, bool), stretch, MAX_DEPTH, "stretch")
    assert none.m == 0 and own.size == 0


def test_slices_and_points_are_checked(spiral):
    assert _slices(spiral, None) == [] and _slices(spiral, "all") == list(spiral.evaluation.slices)
    assert _slices(spiral, [(1, 0)]) == [(1, 0)] and _slices(spiral, np.array([[0, 1]])) == [(0, 1)]
    with pytest.raises(ConfigError, match="^slices must be 'all', None or a list of coordinate pairs, got 'none'"):
        _slices(spiral, "none")
    for bad in ((0, 0), (0, 2), (2, 0), (-1, 1), (1, -1)):
        with pytest.raises(ConfigError, match=rf"^slice \({bad[0]}, {bad[1]}\) needs two different coordinates among "
                                              r"0\.\.1"):
            _slices(spiral, [bad])
    K = sep_neighbourhood(spiral)
    with pytest.raises(ConfigError, match=r"^points must be an \(m, 2\) array, got shape \(2,\)$"):
        certify_flow(spiral, K, SETTINGS, slices=None, points=np.zeros(2), progress=False)
