"""`systems.transform`'s field error against 50-digit references (issue #20, mutation gate of transform.py): the
graph of a system in y is `M f(T y)` with the float inverse `M`, the exact field `T^-1 f(T y) = (I + G) M f(T y)`;
`delta` (and `meta["field_rel_error"]` through two changes of coordinates) must bound `||G||_2`."""

import mpmath
import numpy as np
import pytest

from certroa.errors import ModelError
from certroa.systems.generic import from_equations
from certroa.systems.transform import inverse_error, linear_change


def _g_norm(T_total: np.ndarray, M_total: np.ndarray) -> mpmath.mpf:
    """`||(M T)^-1 - I||_2` of the exact products of the float matrices, to 50 digits."""
    with mpmath.workdps(50):
        MT = mpmath.matrix(M_total.tolist()) * mpmath.matrix(T_total.tolist())
        G = MT**-1 - mpmath.eye(T_total.shape[0])
        return max(mpmath.svd_r(G, compute_uv=False))


def _hilbert(n):
    return np.array([[1.0 / (i + j + 1) for j in range(n)] for i in range(n)])


# a 2x2 T with nearly equal rows (cond ~ 1e8): its float residual I - fl(M T) misses the exact one by more than the
# residual itself, so only the a-priori allowance gamma_{n+2} || |M| |T| ||_F keeps the bound (found by a search of
# 1500 near-singular matrices: the bound without it is 12x below the exact ||G||_2)
NEAR_SINGULAR = np.array([[0.7124528851297495, 0.06147132666942985], [0.7124528785954292, 0.061471317875450966]])


@pytest.mark.parametrize("T", [np.eye(3), np.diag([1e-3, 1.0, 1e3]), _hilbert(4), _hilbert(6),
                               np.random.default_rng(1).standard_normal((5, 5)) + 2 * np.eye(5), NEAR_SINGULAR],
                         ids=["identity", "scaled", "hilbert4", "hilbert6", "random5", "near_singular2"])
def test_inverse_error_bounds_the_exact_residual(T):
    M = np.linalg.inv(T)
    delta = inverse_error(T, M)
    assert _g_norm(T, M) <= delta
    assert delta > 0 and (T.shape[0] != 3 or delta < 1e-14)


def test_a_numerically_singular_T_is_refused():
    with pytest.raises(ModelError, match="^the change of coordinates T is numerically singular; pick a "
                                         "better-conditioned T$"):
        inverse_error(_hilbert(13), np.linalg.inv(_hilbert(13)))


def test_two_changes_of_coordinates_compose_their_errors():
    """z -> y -> x: the graph is M2 M1 f(T1 T2 z); the recorded field error bounds the exact ||(M2 M1 T1 T2)^-1 - I||
    (the parent's error conjugated by T2 and the child's, composed)."""
    from certroa.settings import EvaluationSettings

    s = from_equations(["-x1 + x2**2", "-2*x2", "-x3 + x1*x2", "-3*x4"], name="four",
                       evaluation=EvaluationSettings(window=0.7))
    # an ill-conditioned first change (its error, ~1e-12, dominates) and a well-conditioned second one
    T1, T2 = _hilbert(4), np.random.default_rng(2).standard_normal((4, 4)) + 3 * np.eye(4)
    sy = linear_change(s, T1)
    sz = linear_change(sy, T2, name="z")
    assert sy.name == "four_linear_change" and sz.name == "z" and sy.state_names == ["y1", "y2", "y3", "y4"]
    assert sy.evaluation.window == 0.7 and sz.evaluation == sy.evaluation
    assert sy.meta["linear_change"]["parent_fingerprint"] == s.fingerprint
    assert sz.meta["linear_change"]["parent_fingerprint"] == sy.fingerprint
    M1, M2 = np.array(sy.meta["linear_change"]["T_inv"]), np.array(sz.meta["linear_change"]["T_inv"])
    assert np.array_equal(M1, np.linalg.inv(T1)) and sz.meta["linear_change"]["parent"] == sy.name
    assert _g_norm(T1, M1) <= sy.meta["field_rel_error"]
    with mpmath.workdps(50):  # exact z' = (M2 M1 T1 T2)^-1 f_z(z), the product of the four float matrices
        prod = (mpmath.matrix(M2.tolist()) * mpmath.matrix(M1.tolist()) * mpmath.matrix(T1.tolist())
                * mpmath.matrix(T2.tolist()))
        G = prod**-1 - mpmath.eye(4)
        assert max(mpmath.svd_r(G, compute_uv=False)) <= sz.meta["field_rel_error"]
    assert sz.meta["field_rel_error"] < 1e-9


def test_a_parent_error_is_amplified_by_the_condition_of_the_next_change():
    """y = diag(1e3, 1) z after the near-singular T: the parent's error G1 is conjugated, `T2^-1 G1 T2`, which
    scales its (2, 1) entry by 1e3 (exact ||G|| = 7.7e-6, 100x the parent's 7.8e-8): the recorded error must carry
    the factor cond(T2)."""
    s = from_equations(["-x1 + x2**2", "-2*x2"], name="two")
    sy = linear_change(s, NEAR_SINGULAR)
    T2 = np.diag([1e3, 1.0])
    sz = linear_change(sy, T2)
    M1, M2 = np.array(sy.meta["linear_change"]["T_inv"]), np.array(sz.meta["linear_change"]["T_inv"])
    with mpmath.workdps(60):
        prod = (mpmath.matrix(M2.tolist()) * mpmath.matrix(M1.tolist()) * mpmath.matrix(NEAR_SINGULAR.tolist())
                * mpmath.matrix(T2.tolist()))
        g = max(mpmath.svd_r(prod**-1 - mpmath.eye(2), compute_uv=False))
    assert 50 * sy.meta["field_rel_error"] < g <= sz.meta["field_rel_error"]
