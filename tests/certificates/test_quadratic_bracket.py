"""The tight bracket of the level bisection (`quadratic/bracket.py`): on fields whose decrease limit is known in
closed form it finds that limit from a loose sampled bracket, the state it returns really has `Vdot >= 0` outside
the exclusion, and `certify_quadratic` with it proves a level within rel_tol of the limit in fewer verifier calls."""

import numpy as np
import pytest

import certroa
from certroa.certificates import certify_quadratic, lqr_matrix
from certroa.certificates.quadratic.bracket import decrease_limit, failing_point
from certroa.regions import Ball
from certroa.systems import generic


def _ring(a: float):
    """`x' = -x (1 - x1^2 - a x2^2)`: with V = |x|^2, `Vdot = -2 |x|^2 (1 - x1^2 - a x2^2)` fails first at
    `x = (0, +-1/sqrt(a))` for a > 1: the decrease limit of V is exactly `1 / a`."""
    return generic(lambda x: -x * (1 - x[0] ** 2 - a * x[1] ** 2), n=2)


def test_the_limit_of_a_known_field_is_found_from_a_loose_bracket():
    s, P, ex = _ring(4.0), np.eye(2), Ball(0.05, 2)
    c, x = decrease_limit(s, P, 3.0, ex, np.random.default_rng(0))
    assert x is not None and 0.25 <= c <= 0.25 * (1 + 1e-6)          # never below the true limit, and tight
    assert c == pytest.approx(float(x @ x)) and abs(x[0]) < 1e-3 and abs(abs(x[1]) - 0.5) < 1e-6
    assert 2 * x @ P @ s.f(x[None])[0] >= 0 and not ex.contains(x[None])[0]


def test_nothing_is_returned_where_v_decreases_everywhere():
    s = generic(lambda x: -x, n=2)
    c, x = decrease_limit(s, np.eye(2), 3.0, Ball(0.05, 2), np.random.default_rng(0))
    assert (c, x) == (3.0, None)


def test_a_point_that_decreases_or_lies_in_the_exclusion_is_refused():
    s, P = _ring(1.0), np.eye(2)      # the limit is the unit circle
    assert failing_point(s, P, np.array([0.6, 0.0]), Ball(0.05, 2)) is None              # Vdot < 0 there
    assert failing_point(s, P, np.array([1.0, 0.0]), Ball(1.5, 2)) is None               # in the exclusion
    x = failing_point(s, P, np.array([1.0 - 1e-9, 0.0]), Ball(0.05, 2))                  # nudged outward
    assert x is not None and x[0] >= 1.0 and 2 * x @ s.f(x[None])[0] >= 0


def test_certify_quadratic_with_the_bracket_is_proven_close_and_cheaper():
    s = certroa.load_case("case1")
    P = lqr_matrix(s)
    old = certify_quadratic(s, P, method="lqr", rel_tol=0.1, refine=False)
    new = certify_quadratic(s, P, method="lqr", rel_tol=0.1)
    search = new.evidence["search"]
    assert new.kind == "verified" and new.c < search["c_upper"] <= search["c_sampled"]
    assert new.c * 1.1 >= search["c_upper"] and len(new.evidence["history"]) <= len(old.evidence["history"])
    x = np.asarray(search["decrease_fails_at"])
    assert float(x @ P @ x) == pytest.approx(search["c_upper"]) and 2 * x @ P @ s.f(x[None])[0] >= 0
    assert new.c >= old.c / 1.1
