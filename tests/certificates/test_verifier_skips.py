"""The verifier's two cost skips (session 11), each a test that fails when the skip is broken.

1. No Lipschitz fallback where the candidate reports no finite sups of `||grad V||` / `||Hess V||` (the neural
   "affine" / "crown" bounds report inf): the field's norms are not computed for those cells, and such a cell is
   never proven by that bound (a skip that marks them proven would verify a refuted level) nor dropped from the
   counterexample test (a skip that drops them leaves a refuted level inconclusive).
2. `g(z)` at the centre only for the cells the direct bound left unproven: the codes are the full computation's.
"""

from __future__ import annotations

import numpy as np
import pytest

import certroa
from certroa.certificates import QuadraticCandidate, VerifierSettings, lqr_matrix, sep_neighbourhood, verify_level
from certroa.certificates import verifier as vf
from certroa.certificates.candidate import CellBounds
from certroa.certificates.cells import grid
from certroa.certificates.neural.candidate import NeuralCandidate
from certroa.certificates.neural.network import LyapunovNet


class WithheldSups(QuadraticCandidate):
    """Test-only: the quadratic with its grad / Hess sups withheld (inf) on the cells whose centre has x1 > `at`
    (everywhere by default), as a neural candidate with crown bounds reports them."""

    def __init__(self, P, at=-np.inf):
        super().__init__(P)
        self.at = at

    def bounds_and_lie(self, system, lo, hi, level=None, exclude=None, lie=True):
        cb, direct = super().bounds_and_lie(system, lo, hi, level, exclude, lie)
        off = 0.5 * (lo[:, 0] + hi[:, 0]) > self.at
        inf = np.inf
        return CellBounds(cb.v_lo, cb.v_hi, np.where(off, inf, cb.grad_sup), np.where(off, inf, cb.hess_sup)), direct


NO_DIRECT = VerifierSettings(use_lie_upper=False, max_cells=20_000)


@pytest.fixture(scope="module")
def case1():
    return certroa.load_case("case1")


def test_withheld_sups_never_prove_and_still_find_the_counterexample(case1):
    """Level 3 of the LQR quadratic is refuted on Case I (`test_verifier.test_counterexample_is_real`).  With the
    sups withheld and no direct bound nothing can prove a cell: the verdict must still be refuted, by a real
    counterexample (a skip that marked those cells proven would say verified; one that dropped them from the
    counterexample test, inconclusive)."""
    P = lqr_matrix(case1)
    E = sep_neighbourhood(case1)
    v = verify_level(case1, WithheldSups(P), 3.0, exclude=E, settings=NO_DIRECT)
    assert v.status == "refuted" and v.n_proven == 0
    X = v.counterexamples
    g = np.einsum("mi,mi->m", 2 * X @ P, case1.f(X))  # independent float evaluation
    assert np.all(g >= 0) and np.all(X @ P * X <= 3.0 + 1e-12)
    # and a level the plain quadratic proves is never verified without the sups (nothing proves a cell)
    assert verify_level(case1, QuadraticCandidate(P), 0.05, exclude=E).status == "verified"
    assert verify_level(case1, WithheldSups(P), 0.05, exclude=E, settings=NO_DIRECT).status != "verified"


def test_the_skip_changes_only_the_cells_without_sups(case1):
    """Cell by cell: where the sups are finite the codes are the plain candidate's; where they are withheld a cell
    the Lipschitz bound proved (3) is left unproven (0), every other code is unchanged."""
    P = lqr_matrix(case1)
    E = sep_neighbourhood(case1)
    lo, hi = grid(-np.ones(2), np.ones(2), 200)
    plain, _ = vf.classify_cells(case1, QuadraticCandidate(P), 1.0, E, lo, hi, NO_DIRECT)
    half, _ = vf.classify_cells(case1, WithheldSups(P, at=0.0), 1.0, E, lo, hi, NO_DIRECT)
    off = 0.5 * (lo[:, 0] + hi[:, 0]) > 0.0
    # the test has cells of each kind: proven by the Lipschitz bound on both sides, counterexamples
    assert np.sum(~off & (plain == 3)) > 100 and np.sum(off & (plain == 3)) > 100 and np.sum(plain == 5) > 100
    expected = np.where(off & (plain == 3), 0, plain)
    np.testing.assert_array_equal(half, expected)


def test_no_field_norm_for_a_crown_candidate(case1, monkeypatch):
    """A neural candidate with crown bounds: the verifier never evaluates `f_norm` / `jac_norm` (their two
    interval tapes per cell bought nothing: its sups are inf), and its verdict is unchanged by the skip."""
    net = LyapunovNet(2, (8, 8), seed=3).arrays()
    cand = NeuralCandidate(net, bounds="crown")
    E = sep_neighbourhood(case1)
    s = VerifierSettings(max_cells=3000, roundoff=1e-9)
    c = float(cand.value(np.array([[0.3, 0.0]]))[0])
    before = verify_level(case1, cand, c, exclude=E, domain=(-np.ones(2), np.ones(2)), settings=s)

    def forbidden(*a, **k):
        raise AssertionError("field norm evaluated for cells without finite sups")

    monkeypatch.setattr(vf, "f_norm", forbidden)
    monkeypatch.setattr(vf, "jac_norm", forbidden)
    after = verify_level(case1, cand, c, exclude=E, domain=(-np.ones(2), np.ones(2)), settings=s)
    # a random network: refuted, i.e. its cells reached the test of the cells the direct bound left unproven
    assert after.status == "refuted" and (after.status, after.n_cells, after.n_proven) == (
        before.status, before.n_cells, before.n_proven)


def test_centre_value_only_where_the_direct_bound_did_not_prove(case1, monkeypatch):
    """`_centre_lie` gets exactly the cells left unproven by the direct bound, and the codes are those of computing
    it on every live cell (the old order)."""
    P = lqr_matrix(case1)
    E = sep_neighbourhood(case1)
    lo, hi = grid(-np.ones(2) * 0.5, np.ones(2) * 0.5, 20)
    s = VerifierSettings()
    rows = []
    real = vf._centre_lie

    def spy(system, candidate, z, roundoff):
        rows.append(z.shape[0])
        return real(system, candidate, z, roundoff)

    monkeypatch.setattr(vf, "_centre_lie", spy)
    code, _ = vf.classify_cells(case1, QuadraticCandidate(P), 0.3, E, lo, hi, s)
    assert np.sum(code == 4) > 10 and rows == [int(np.sum((code == 0) | (code == 3) | (code == 5)))]
    # the old order: the centre value on every live cell first, then the same tests
    live = (code != 1) & (code != 2)
    g_lo, _ = real(case1, QuadraticCandidate(P), 0.5 * (lo[live] + hi[live]), s.roundoff)
    z = 0.5 * (lo[live] + hi[live])
    bad_old = (g_lo >= 0) & (QuadraticCandidate(P).value(z) <= 0.3) & ~E.contains(z) & (code[live] != 4) & (
        code[live] != 3)
    np.testing.assert_array_equal(code[live] == 5, bad_old)
