"""The box lookup behind the chain entry test and `FlowCertified.contains` (`box_index.py`, `region.py`) against
brute force: the lowest-index closed box containing each query box, with queries on faces and one ulp outside,
boxes of very different sizes, degenerate (zero-width) boxes, non-finite queries, and the region's one membership
rule `x in K or in some box`, its bounding box and its save / load."""

from __future__ import annotations

import numpy as np

import certroa
from certroa.certificates.flow.box_index import BoxIndex
from certroa.certificates.flow.region import FlowCertified
from certroa.regions import Ball, QuadraticSublevel, Union


def brute(lo, hi, qlo, qhi):
    inside = np.all((lo[None] <= qlo[:, None]) & (qhi[:, None] <= hi[None]), axis=2)
    return np.where(inside.any(1), np.argmax(inside, axis=1), -1)


def boxes(rng, m, n):
    lo = rng.uniform(-1.0, 1.0, (m, n))
    size = rng.uniform(0.0, 0.4, (m, n)) * rng.choice([0.05, 1.0, 3.0], (m, 1))   # small, medium, large boxes
    size[:3] = 0.0                                                              # degenerate: points
    size[3, 0] = 0.0                                                            # a flat box
    return lo, lo + size


def queries(rng, lo, hi, k):
    """Sub-boxes of registered boxes (some touching their faces), the boxes themselves, their corners, boxes one ulp
    past a face, and random boxes."""
    m, n = lo.shape
    j = rng.integers(0, m, k)
    a, b = rng.uniform(size=(k, n)), rng.uniform(size=(k, n))
    qlo = lo[j] + np.minimum(a, b) * (hi[j] - lo[j])
    qhi = lo[j] + np.maximum(a, b) * (hi[j] - lo[j])
    qlo[: k // 4], qhi[: k // 4] = lo[j[: k // 4]], hi[j[: k // 4]]                # the whole box: faces touch
    out_lo, out_hi = lo[j].copy(), hi[j].copy()
    ax = rng.integers(0, n, k)
    up = rng.random(k) < 0.5
    out_hi[up, ax[up]] = np.nextafter(out_hi[up, ax[up]], np.inf)              # one ulp past the upper face
    out_lo[~up, ax[~up]] = np.nextafter(out_lo[~up, ax[~up]], -np.inf)         # ... or the lower face
    c = rng.uniform(-1.2, 1.5, (k, n))
    r = rng.uniform(0.0, 0.2, (k, n))
    pts = lo[j]
    return (np.vstack([qlo, out_lo, c - r, pts, hi[j]]), np.vstack([qhi, out_hi, c + r, pts, hi[j]]))


def test_find_is_the_lowest_box_containing_the_query():
    rng = np.random.default_rng(0)
    for n, m in ((1, 30), (2, 200), (3, 150)):
        lo, hi = boxes(rng, m, n)
        idx = BoxIndex(lo, hi)
        qlo, qhi = queries(rng, lo, hi, 400)
        got, ref = idx.find(qlo, qhi), brute(lo, hi, qlo, qhi)
        assert np.array_equal(got, ref) and got.dtype == np.int64 and idx.n == n
        assert 0.2 < np.mean(ref >= 0) < 0.95                        # both outcomes occur
        assert np.array_equal(idx.contains_points(qlo), brute(lo, hi, qlo, qlo) >= 0)
        assert len(idx) == m


def test_overlapping_boxes_give_the_lowest_index_and_a_one_ulp_overhang_is_refused():
    lo = np.array([[0.0, 0.0], [0.0, 0.0], [-1.0, -1.0]])
    hi = np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])
    idx = BoxIndex(lo, hi)
    q = np.array([[0.2, 0.2], [1.5, 0.5], [-0.5, 2.5], [0.0, 0.0]])
    assert list(idx.find(q, q)) == [0, 1, 2, 0]
    assert list(idx.find(np.array([[0.0, 0.0]]), np.array([[1.0, np.nextafter(1.0, 2.0)]]))) == [1]
    assert list(idx.find(np.array([[-1.0, np.nextafter(-1.0, -2.0)]]), np.array([[0.0, 0.0]]))) == [-1]
    assert list(idx.find(np.array([[-1.0, -1.0]]), np.array([[3.0, 3.0]]))) == [2]


def test_non_finite_and_empty_queries_and_an_empty_index():
    idx = BoxIndex(np.array([[-1.0, -1.0]]), np.array([[1.0, 1.0]]))
    bad = np.array([[np.nan, 0.0], [-np.inf, 0.0], [0.0, 0.0]])
    assert list(idx.find(bad, np.array([[0.0, 0.0], [0.0, 0.0], [np.inf, 0.0]]))) == [-1, -1, -1]
    assert idx.find(np.zeros((0, 2)), np.zeros((0, 2))).shape == (0,)
    empty = BoxIndex(np.zeros((0, 2)), np.zeros((0, 2)))
    assert len(empty) == 0 and list(empty.contains_points(np.zeros((3, 2)))) == [False] * 3
    one = BoxIndex(np.array([0.0, 0.0]), np.array([1.0, 2.0]))                # a single box as (n,) arrays
    assert list(one.contains_points(np.array([[0.5, 1.5], [1.5, 0.5]]))) == [True, False]


def flow_region(core, rng):
    lo, hi = boxes(rng, 60, 2)
    m = lo.shape[0]
    return FlowCertified(core, {"lo": lo, "hi": hi, "t_entry": rng.uniform(0, 3, m), "width": np.ones(m),
                                "target": np.zeros(m, np.int64), "family": np.full(m, 2), "depth": np.zeros(m, int)})


def test_flow_region_is_k_or_a_box_everywhere(tmp_path):
    rng = np.random.default_rng(1)
    core = QuadraticSublevel(np.diag([4.0, 1.0]), 0.3)
    R = flow_region(core, rng)
    lo, hi = R.boxes["lo"], R.boxes["hi"]
    X = np.vstack([rng.uniform(-1.5, 1.5, (4000, 2)), lo, hi, 0.5 * (lo + hi), np.nextafter(hi, np.inf)])
    ref = core.contains(X) | (brute(lo, hi, X, X) >= 0)
    assert np.array_equal(R.contains(X), ref) and 0.1 < ref.mean() < 0.9
    assert R.n_boxes == 60 and R.kind == "reference" and R.proof is None and R.name == "flow"
    back = certroa.load_region(R.save(tmp_path / "r.npz"))
    assert np.array_equal(back.contains(X), ref) and back.kind == "reference" and back.name == "flow"
    for k in R.boxes:
        assert np.array_equal(back.boxes[k], R.boxes[k])


def test_bounding_box_holds_the_core_and_every_box():
    rng = np.random.default_rng(2)
    R = flow_region(Ball(0.5, 2, center=np.array([1.2, -1.4])), rng)
    blo, bhi = R.bounding_box()
    lo, hi = R.boxes["lo"], R.boxes["hi"]
    assert np.array_equal(blo, np.minimum(lo.min(0), [0.7, -1.9]))
    assert np.array_equal(bhi, np.maximum(hi.max(0), [1.7, -0.9]))
    unknown = Union([Ball(0.5, 2), NoBox(0.2, 2)])                                # a core without a box: none
    assert unknown.bounding_box() is None and flow_region(unknown, rng).bounding_box() is None


class NoBox(Ball):
    """A ball that does not tell its bounding box (as a region type without one)."""

    def bounding_box(self):
        return None


def test_box_arrays_are_stored_as_float_rows():
    """One box given as `(n,)` integer arrays is stored as `(1, n)` float rows (the saved arrays and the index)."""
    one = {"lo": np.array([0, 0]), "hi": np.array([1, 2]), "t_entry": [0.5], "width": [1.0], "target": [0],
           "family": [2], "depth": [0]}
    R = FlowCertified(Ball(0.1, 2, center=np.array([5.0, 5.0])), one)
    for k in ("lo", "hi"):
        assert R.boxes[k].shape == (1, 2) and R.boxes[k].dtype == np.float64
    assert list(R.contains(np.array([[0.5, 1.5], [1.5, 0.5], [5.0, 5.05]]))) == [True, False, True]


def _quadtree(rng, n, levels):
    """Dyadic cells of many sizes on [-1, 1]^n (a proven quadtree's boxes), some repeated, in random order."""
    lo, hi = [], []
    for lv in range(levels):
        k = 2 ** lv
        idx = rng.integers(0, k, (40, n))
        lo.append(-1.0 + 2.0 * idx / k)
        hi.append(-1.0 + 2.0 * (idx + 1) / k)
    lo, hi = np.vstack(lo), np.vstack(hi)
    perm = rng.permutation(lo.shape[0])
    return lo[perm], hi[perm]


def test_boxes_of_many_sizes_and_chunked_lookups_give_the_brute_force_answer(monkeypatch):
    # size classes from edge 2 down to 2^-6, overlapping (nested) cells, lookups cut into pieces of a few pairs
    from certroa.certificates.flow import box_index

    rng = np.random.default_rng(3)
    for n, levels in ((2, 8), (4, 5), (6, 4)):
        lo, hi = _quadtree(rng, n, levels)
        idx = BoxIndex(lo, hi)
        assert len(idx.grids) == levels                      # one grid per size class
        qlo, qhi = queries(rng, lo, hi, 300)
        ref = brute(lo, hi, qlo, qhi)
        assert np.array_equal(idx.find(qlo, qhi), ref)
        monkeypatch.setattr(box_index, "PAIRS", 7)
        assert np.array_equal(idx.find(qlo, qhi), ref)
        monkeypatch.undo()
        assert 0.2 < np.mean(ref >= 0) < 0.95
