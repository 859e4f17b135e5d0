"""The cell test's margins, each against the mutant that would break it (issue #20, "Why"); mutants live here only.

* Lipschitz constant `L_g = sup||Hess V|| sup||f|| + sup||grad V|| sup||Df||`: the mutant takes the max of the two
  terms (`MaxLipschitz`).  On `switch_system` both terms are equal to within 2 % where `g = grad V . f` changes sign
  (the field is linear and symmetric there, `f ~ diag(1, -1) x`, so `grad g = 4 A x` reaches the sum exactly).
* Covering radius `r = ||hi - lo||_2 / 2`: the mutant scales it by 0.8 (`ShortRadius`); region level on the kink
  system (purpose_built.py) with a wide tent: the mutated verifier proves `{|x|^2 <= 1.5}`, the certifier contract
  finds unstable states in it, the production verifier refutes it.
* Exclusion: a cell is dropped as excluded only when the whole box lies in E; the mutant asks only its centre
  (`centre_only`).  Boxes straddling E's boundary (centre inside, a corner outside) must not be dropped.
"""

from fractions import Fraction
from itertools import product

import casadi as ca
import numpy as np
import pytest
from purpose_built import kink_system

from certroa.certificates import QuadraticCandidate, SoundCellTest, VerifierSettings, sep_neighbourhood, verify_level
from certroa.certificates.verifier import _inside_exclusion, classify_cells
from certroa.regions import Ball, QuadraticSublevel
from certroa.systems import generic
from certroa.systems.bounds import f_norm, jac_norm
from certroa.testing import assume_verified, check_certifier

PROVEN = 3


class MaxLipschitz(SoundCellTest):
    """MUTANT: `max` of the two product-rule terms instead of their sum."""

    name = "max_lipschitz"

    def lipschitz(self, hess_sup, grad_sup, f_sup, df_sup):
        return np.maximum(hess_sup * f_sup, grad_sup * df_sup)


class ShortRadius(SoundCellTest):
    """MUTANT: the covering radius times 0.8."""

    name = "short_radius"

    def covering_radius(self, lo, hi):
        return 0.8 * super().covering_radius(lo, hi)


def centre_only(exclude, lo, hi):
    """MUTANT of `verifier._inside_exclusion`: a cell is excluded when its centre is in E."""
    return exclude.contains(0.5 * (lo + hi))


def switch_system():
    """`x1' = tanh(5 (x1^2 - 1/2)) x1, x2' = -x2`: Hurwitz at 0 (`x1' ~ -0.99 x1`), `f ~ (x1, -x2)` for x1 >= 1.1."""
    return generic(lambda x: ca.vertcat(ca.tanh(5 * (x[0] ** 2 - 0.5)) * x[0], -x[1]), 2, name="switch")


def _code(system, cand, lo, hi, cell_test):
    s = VerifierSettings(use_lie_upper=False)  # the Lipschitz path: the one both mutants change
    return int(classify_cells(system, cand, 1e9, None, lo[None], hi[None], s, cell_test)[0][0])


def _dense_max_lie(system, cand, lo, hi, k=61):
    u = np.linspace(0.0, 1.0, k)
    X = np.stack(np.meshgrid(lo[0] + (hi[0] - lo[0]) * u, lo[1] + (hi[1] - lo[1]) * u), -1).reshape(-1, 2)
    return cand.lie(system, X).max()


@pytest.mark.parametrize("z2, h", [(1.25, 0.04), (1.295, 0.07), (1.34, 0.1)])
def test_lipschitz_constant_is_the_sum_of_both_terms(z2, h):
    """Kills `max_lipschitz` (the max of the two terms): a cell with Vdot >= 0 at some point that the mutant proves."""
    system, cand = switch_system(), QuadraticCandidate(np.eye(2))
    lo, hi = np.array([1.2 - h, z2 - h]), np.array([1.2 + h, z2 + h])
    cb = cand.cell_bounds(lo[None], hi[None])
    a = float(cb.hess_sup[0] * f_norm(system, lo[None], hi[None])[0])
    b = float(cb.grad_sup[0] * jac_norm(system, lo[None], hi[None])[0])
    assert 0.9 < a / b < 1.1  # both terms matter: the max is about half the sum
    assert _dense_max_lie(system, cand, lo, hi) > 0  # the cell holds states with Vdot > 0
    assert _code(system, cand, lo, hi, MaxLipschitz()) == PROVEN
    assert _code(system, cand, lo, hi, SoundCellTest()) != PROVEN


def test_short_covering_radius_is_caught_at_region_level():
    """Kills `short_radius` (the covering radius times 0.8) at region level: the mutant proves a level whose set holds
    unstable states (the radial shadow of the kink's diamond stops on its curve of equilibria)."""
    cand, c, k = QuadraticCandidate(np.eye(2)), 1.5, 21
    lo0, hi0 = cand.sublevel_box(c)
    edges = np.linspace(lo0[0], hi0[0], k + 1)
    p = edges[np.argmin(np.abs(edges - 0.72))]  # a vertex of the verifier's initial grid, near radius 1
    system = kink_system(p, r=0.6, delta=0.005)
    E = assume_verified(Ball(0.3, 2, name="sep ball"), system, "f = -x on |x| < 0.3: an invariant ball in the ROA")
    s = VerifierSettings(initial_split=k, use_lie_upper=False)
    broken = verify_level(system, cand, c, exclude=E, settings=s, cell_test=ShortRadius())
    assert broken.status == "verified" and not broken.proven
    # what the mutant would hand out had it been the production cell test
    claimed = assume_verified(QuadraticSublevel(np.eye(2), c, name="short_radius",
                                                evidence={"exclusion": {"type": "ball", "radius": 0.3}}), system,
                              "what the mutant proves")
    with pytest.raises(AssertionError, match="unstable"):  # 22 of 24000 measured
        check_certifier(system, claimed, n=20_000, n_boundary=4_000, exclude=E)
    assert verify_level(system, cand, c, exclude=E, settings=s).status == "refuted"


def _corners_inside(E, lo, hi) -> np.ndarray:
    """`(m,)` exact test that every corner of each box is in E (a convex set holds the box iff it holds its corners):
    `x^T P x <= c` in rational arithmetic on the float corners, or `|x - centre| <= radius` for a ball."""
    n = lo.shape[1]
    out = np.ones(lo.shape[0], bool)
    for i in range(lo.shape[0]):
        for pick in product((0, 1), repeat=n):
            x = [Fraction(float(hi[i, j] if pick[j] else lo[i, j])) for j in range(n)]
            if isinstance(E, Ball):
                d = [x[j] - Fraction(float(E.center[j])) for j in range(n)]
                ok = sum(v * v for v in d) <= Fraction(E.radius) ** 2
            else:
                P = [[Fraction(float(E.P[a, b])) for b in range(n)] for a in range(n)]
                ok = sum(x[a] * P[a][b] * x[b] for a in range(n) for b in range(n)) <= Fraction(E.c)
            if not ok:
                out[i] = False
                break
    return out


def _straddling_boxes(E, m, rng):
    """`(lo, hi)` of m boxes whose centres lie in E near its boundary, with half-widths from tiny to large."""
    n = E.n
    box = E.bounding_box()
    Z = []
    while len(Z) < m:
        X = rng.uniform(box[0], box[1], (4 * m, n))
        Z.extend(X[E.contains(X)])
    Z = np.array(Z[:m])
    s = E.value(Z) / E.c if isinstance(E, QuadraticSublevel) else np.linalg.norm(Z - E.center, axis=1) ** 2 / \
        E.radius**2
    Z = Z / np.sqrt(np.maximum(s, 1e-12))[:, None] * rng.uniform(0.98, 1.0, (m, 1))  # pushed towards the boundary
    half = (box[1] - box[0]) * 10.0 ** rng.uniform(-5, -1, (m, 1)) * rng.uniform(0.2, 1.0, (m, n))
    return Z - half, Z + half


def _exclusion_sets(cases):
    E1, E2 = sep_neighbourhood(cases["case1"]), sep_neighbourhood(cases["case2"])
    return [E1, E2, Ball(0.3, 3, center=[0.1, -0.2, 0.05])]  # the box test reads only the set


@pytest.mark.parametrize("k", [0, 1, 2], ids=["case1_sep", "case2_sep", "ball"])
def test_boxes_straddling_the_exclusion_boundary_are_not_excluded(cases, k, rng):
    """Kills `centre_only` (a cell excluded when its centre is in E): every box the test drops lies in E whole."""
    E = _exclusion_sets(cases)[k]
    lo, hi = _straddling_boxes(E, 400, rng)
    exact = _corners_inside(E, lo, hi)
    assert 50 < exact.sum() < 350  # both kinds are there: boxes inside E and boxes reaching out of it
    dropped = _inside_exclusion(E, lo, hi)
    assert not np.any(dropped & ~exact), "a box reaching out of E was dropped as excluded"
    assert dropped.sum() >= 0.8 * exact.sum()  # and the test is not vacuous: it drops most boxes really inside
    # the same check catches the mutant
    assert np.any(centre_only(E, lo, hi) & ~exact)
