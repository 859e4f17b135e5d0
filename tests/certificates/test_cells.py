"""Cells (certificates/cells.py) against hand-written exact answers: the bisection, the grid, the face cover and
the box a level is verified on.  Every coordinate below is a dyadic number, so the expected corners are exact
(no tolerance): a cell put on the wrong axis, at the wrong place or left out is a difference of a whole cell."""

import numpy as np
import pytest

from certroa.certificates import QuadraticCandidate
from certroa.certificates.cells import domain_box, faces, grid, split
from certroa.errors import ConfigError
from certroa.regions import Box


def test_split_bisects_each_box_along_its_own_longest_edge():
    # box 0: longest edge is axis 1 although its corners have the larger values on axis 0 (|lo| + |hi| misleads);
    # box 1: longest edge is axis 0; the halves of every box come first, then the second halves
    lo = np.array([[10.0, 0.0], [-3.0, 5.0]])
    hi = np.array([[11.0, 4.0], [1.0, 6.0]])
    clo, chi = split(lo, hi)
    np.testing.assert_array_equal(clo, [[10.0, 0.0], [-3.0, 5.0], [10.0, 2.0], [-1.0, 5.0]])
    np.testing.assert_array_equal(chi, [[11.0, 2.0], [-1.0, 6.0], [11.0, 4.0], [1.0, 6.0]])
    np.testing.assert_array_equal(lo, [[10.0, 0.0], [-3.0, 5.0]])  # the inputs are not changed
    np.testing.assert_array_equal(hi, [[11.0, 4.0], [1.0, 6.0]])


def test_split_of_a_3d_box_and_of_a_degenerate_face_cell():
    lo = np.array([[0.0, -1.0, 2.0], [0.5, 0.0, 0.0]])
    hi = np.array([[1.0, 1.0, 2.5], [0.5, 0.25, 1.0]])  # box 1 has zero width on axis 0 (a face cell)
    clo, chi = split(lo, hi)
    np.testing.assert_array_equal(clo, [[0.0, -1.0, 2.0], [0.5, 0.0, 0.0], [0.0, 0.0, 2.0], [0.5, 0.0, 0.5]])
    np.testing.assert_array_equal(chi, [[1.0, 0.0, 2.5], [0.5, 0.25, 0.5], [1.0, 1.0, 2.5], [0.5, 0.25, 1.0]])


def test_grid_lists_every_cell_of_the_box_once():
    lo, hi = np.array([-1.0, 2.0]), np.array([1.0, 3.0])
    glo, ghi = grid(lo, hi, 2)
    # row-major in the axes ("ij"): axis 0 is the slow index
    np.testing.assert_array_equal(glo, [[-1.0, 2.0], [-1.0, 2.5], [0.0, 2.0], [0.0, 2.5]])
    np.testing.assert_array_equal(ghi, [[0.0, 2.5], [0.0, 3.0], [1.0, 2.5], [1.0, 3.0]])
    glo, ghi = grid(np.array([0.0, 0.0, 0.0]), np.array([4.0, 2.0, 1.0]), 4)
    assert glo.shape == ghi.shape == (64, 3)
    np.testing.assert_array_equal(ghi - glo, np.tile([1.0, 0.5, 0.25], (64, 1)))
    cells = {tuple(x) for x in glo}  # 64 distinct cells, together exactly the box
    assert len(cells) == 64 and glo.min(0).tolist() == [0, 0, 0] and ghi.max(0).tolist() == [4, 2, 1]
    np.testing.assert_array_equal(grid(lo, hi, 1)[0], [lo])
    np.testing.assert_array_equal(grid(lo, hi, 1)[1], [hi])


def test_faces_cover_the_boundary_of_the_box():
    lo, hi = np.array([-1.0, 0.0]), np.array([1.0, 4.0])
    flo, fhi = faces(lo, hi, 2)
    # a k^(n-1) grid per face, each cell once, in the order x0 = lo, x0 = hi, x1 = lo, x1 = hi
    expect = [[(-1.0, 0.0), (-1.0, 2.0)], [(-1.0, 2.0), (-1.0, 4.0)],   # x0 = -1
              [(1.0, 0.0), (1.0, 2.0)], [(1.0, 2.0), (1.0, 4.0)],       # x0 = +1
              [(-1.0, 0.0), (0.0, 0.0)], [(0.0, 0.0), (1.0, 0.0)],      # x1 = 0
              [(-1.0, 4.0), (0.0, 4.0)], [(0.0, 4.0), (1.0, 4.0)]]      # x1 = 4
    got = [[tuple(a), tuple(b)] for a, b in zip(flo.tolist(), fhi.tolist(), strict=True)]
    assert got == [[tuple(a), tuple(b)] for a, b in expect]
    np.testing.assert_array_equal(lo, [-1.0, 0.0])  # the inputs are not changed
    np.testing.assert_array_equal(hi, [1.0, 4.0])
    flo, fhi = faces(np.zeros(3), np.ones(3), 3)
    assert flo.shape == (6 * 9, 3)
    assert np.all(np.sum(flo == fhi, 1) == 1)  # each a degenerate box of one face
    assert len({(tuple(a), tuple(b)) for a, b in zip(flo.tolist(), fhi.tolist(), strict=True)}) == 6 * 9


def _faces_k_times(lo, hi, k):
    """The face cover as it was built before session 8: a k^n grid of each face's zero-width box, so every face
    cell appears k times (the reference the cover without repeats must equal as a set, in first-seen order)."""
    out_lo, out_hi = [], []
    for i in range(lo.size):
        for side in (lo[i], hi[i]):
            a, b = lo.copy(), hi.copy()
            a[i] = b[i] = side
            glo, ghi = grid(a, b, k)
            out_lo.append(glo)
            out_hi.append(ghi)
    return np.concatenate(out_lo), np.concatenate(out_hi)


@pytest.mark.parametrize("n,k", [(1, 3), (2, 1), (2, 5), (3, 4), (4, 3), (5, 2)])
def test_faces_are_the_earlier_cover_without_its_repeats(n, k):
    rng = np.random.default_rng(10 * n + k)
    lo = rng.uniform(-2.0, 0.0, n)        # not dyadic: linspace's own rounding must agree too
    hi = lo + rng.uniform(0.1, 3.0, n)
    flo, fhi = faces(lo, hi, k)
    olo, ohi = _faces_k_times(lo, hi, k)
    new = [tuple(a) + tuple(b) for a, b in zip(flo.tolist(), fhi.tolist(), strict=True)]
    old = [tuple(a) + tuple(b) for a, b in zip(olo.tolist(), ohi.tolist(), strict=True)]
    assert len(new) == 2 * n * k ** (n - 1) == len(set(new))   # each cell once
    assert len(old) == k * len(new)
    assert new == list(dict.fromkeys(old))                      # the same cells, bitwise, in first-seen order


def test_domain_box_prefers_the_candidate_box_when_it_fits():
    cand = QuadraticCandidate(np.diag([1.0, 4.0]))  # {V <= 1}: |x0| <= 1, |x1| <= 1/2
    blo, bhi = cand.sublevel_box(1.0)
    assert np.all(blo <= [-1.0, -0.5]) and np.all(bhi >= [1.0, 0.5]) and np.all(bhi < [1.001, 0.5001])
    lo, hi, face = domain_box(cand, 1.0, None)
    np.testing.assert_array_equal(lo, blo)
    np.testing.assert_array_equal(hi, bhi)
    assert face is False
    lo, hi, face = domain_box(cand, 1.0, Box([-2.0, -1.0], [2.0, 1.0]))  # the box fits inside the domain
    np.testing.assert_array_equal(lo, blo)
    assert face is False
    lo, hi, face = domain_box(cand, 1.0, (blo, bhi))  # exactly equal (closed comparisons)
    np.testing.assert_array_equal(hi, bhi)
    assert face is False


@pytest.mark.parametrize("dom", [([-2.0, -0.25], [2.0, 1.0]), ([-2.0, -1.0], [2.0, 0.25]),
                                 ([-0.5, -1.0], [2.0, 1.0]), ([-2.0, -1.0], [0.5, 1.0])])
def test_domain_box_falls_back_to_a_domain_that_cuts_the_level_set(dom):
    cand = QuadraticCandidate(np.diag([1.0, 4.0]))
    lo, hi, face = domain_box(cand, 1.0, Box(*dom))
    np.testing.assert_array_equal(lo, dom[0])
    np.testing.assert_array_equal(hi, dom[1])
    assert face is True
    lo, hi, face = domain_box(cand, 1.0, (list(dom[0]), list(dom[1])))  # a plain (lo, hi) pair
    assert face is True and lo.dtype == hi.dtype == np.float64
    np.testing.assert_array_equal(lo, dom[0])


def test_domain_box_reads_integer_corners_as_floats():
    cand = QuadraticCandidate(np.diag([1.0, 4.0]))
    lo, hi, face = domain_box(cand, 4.0, ([-1, -2], [3, 2]))  # {V <= 4}: |x0| <= 2 reaches out of [-1, 3]
    assert face is True and lo.dtype == hi.dtype == np.float64
    np.testing.assert_array_equal(lo, [-1.0, -2.0])
    np.testing.assert_array_equal(hi, [3.0, 2.0])


class _NoBox(QuadraticCandidate):
    def sublevel_box(self, c):
        return None


def test_domain_box_without_a_candidate_box():
    cand = _NoBox(np.eye(2))
    lo, hi, face = domain_box(cand, 1.0, ([-1.0, -2.0], [3.0, 2.0]))
    np.testing.assert_array_equal(lo, [-1.0, -2.0])
    np.testing.assert_array_equal(hi, [3.0, 2.0])
    assert face is True
    with pytest.raises(ConfigError, match=r"^this candidate cannot bound \{V <= c\}; pass domain=\(lo, hi\), a box "
                                          r"whose boundary lies outside the sublevel set$"):
        domain_box(cand, 1.0, None)


@pytest.mark.parametrize("dom", [([0.0, 0.0], [1.0, 0.0]), ([0.0, 2.0], [1.0, 1.0]), ([0.0], [1.0]),
                                 ([0.0, 0.0], [1.0, 1.0, 1.0]), ([0.0, 0.0, 0.0], [1.0, 1.0])])
def test_domain_box_refuses_a_bad_domain(dom):
    with pytest.raises(ConfigError, match=r"^domain must be a Box or \(lo, hi\) of shape \(2,\) with lo < hi$"):
        domain_box(QuadraticCandidate(np.eye(2)), 1.0, dom)
