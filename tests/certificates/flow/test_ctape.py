"""The compiled interval interpreter (`ctape.py`): its enclosures contain exact references (mpmath at 50 digits,
Fraction for the rounding steps), agree with the numpy replay up to a few ulps, and the numpy replay is the
fallback when no compiler works."""

import pickle
from fractions import Fraction

import casadi as ca
import numpy as np
import pytest
from proven import proven

import certroa
from certroa.certificates.flow import FlowSettings, TargetSet, TaylorStep, TaylorTapes, ctape, integrate, targets_of
from certroa.errors import ModelError
from certroa.systems.tape import Tape

mpmath = pytest.importorskip("mpmath")

x = ca.SX.sym("x", 3)
# every operation the interpreter knows, in one expression list (fabs / sign are exercised in test_mixed_ops)
EXPRS = [
    ca.sin(3 * x[0] - x[1]) * ca.cos(x[0] - x[1]) + x[2] / (2.5 + x[1] ** 2),
    ca.exp(0.7 * x[0]) - ca.log(3.0 + x[1]) + ca.sqrt(1.5 + x[2]),
    ca.tanh(2 * x[0] * x[1]) + ca.atan(x[2] - 0.3) - (x[0] + x[2]) ** 3,
    (1.7 + x[1]) ** 2.5 + x[0] / (x[1] - 4.0) + 3.0 / (2.0 + x[2]) ** 2 - 2 * x[0] + x[1] * x[2] ** 2,
    ca.fabs(x[0] - 0.1) * ca.sign(x[1] + 0.05) - ca.sin(x[2]) ** 2 - ca.cos(x[2]),
]
MP = [
    lambda a, b, c: mpmath.sin(3 * a - b) * mpmath.cos(a - b) + c / (mpmath.mpf(2.5) + b ** 2),
    lambda a, b, c: mpmath.exp(mpmath.mpf(0.7) * a) - mpmath.log(3 + b) + mpmath.sqrt(mpmath.mpf(1.5) + c),
    lambda a, b, c: mpmath.tanh(2 * a * b) + mpmath.atan(c - mpmath.mpf(0.3)) - (a + c) ** 3,
    lambda a, b, c: (mpmath.mpf(1.7) + b) ** mpmath.mpf(2.5) + a / (b - 4) + 3 / (2 + c) ** 2 - 2 * a + b * c ** 2,
    lambda a, b, c: abs(a - mpmath.mpf(0.1)) * mpmath.sign(b + mpmath.mpf(0.05)) - mpmath.sin(c) ** 2 - mpmath.cos(c),
]


def boxes(m, rng, width):
    centre = rng.uniform(-1.0, 1.0, (m, 3))
    half = width * rng.uniform(0.0, 1.0, (m, 3))
    return centre - half, centre + half


@pytest.fixture(scope="module")
def tape():
    return Tape(x, ca.vertcat(*EXPRS))


@pytest.mark.parametrize("width", [0.0, 1e-6, 0.05, 0.45])  # inside the domains of log, sqrt, pow
def test_compiled_enclosures_contain_mpmath_values(tape, width):
    """Points of each box (corners, centre, random), evaluated at 50 digits, lie in the compiled enclosure."""
    mpmath.mp.dps = 50
    rng = np.random.default_rng(int(width * 1e6) + 1)
    lo, hi = boxes(40, rng, width)
    clo, chi = ctape.CompiledTapes({"t": tape}).interval("t", lo, hi)
    checked = 0
    for k in range(lo.shape[0]):
        pts = [lo[k], hi[k], 0.5 * (lo[k] + hi[k])] + list(rng.uniform(lo[k], hi[k], (6, 3)))
        for p in pts:
            args = [mpmath.mpf(float(v)) for v in p]
            for j, fn in enumerate(MP):
                val = fn(*args)
                assert mpmath.mpf(float(clo[k, j])) <= val <= mpmath.mpf(float(chi[k, j])), (k, j, p)
                checked += 1
    assert checked == 40 * 9 * len(MP)


def test_point_boxes_are_tight_and_rigorous(tape):
    """At a point box the enclosure holds the exact value and is a few ulps wide."""
    mpmath.mp.dps = 50
    lo, _ = boxes(200, np.random.default_rng(7), 0.0)
    clo, chi = ctape.CompiledTapes({"t": tape}).interval("t", lo, lo)
    for k in range(0, 200, 20):
        for j, fn in enumerate(MP[:4]):
            val = fn(*[mpmath.mpf(float(v)) for v in lo[k]])
            assert clo[k, j] <= val <= chi[k, j]
    scale = np.maximum(np.abs(clo[:, :4]), np.abs(chi[:, :4])) + 1.0
    assert np.all(chi[:, :4] - clo[:, :4] <= 1e-12 * scale)


def test_compiled_agrees_with_numpy_replay(tape):
    """Same rules: the enclosures differ by a few ulps of the quantities involved, never more."""
    for width in (0.0, 1e-4, 0.3):
        lo, hi = boxes(500, np.random.default_rng(3), width)
        clo, chi = ctape.CompiledTapes({"t": tape}).interval("t", lo, hi)
        nlo, nhi = tape.interval(lo, hi)
        scale = np.maximum(np.abs(nlo), np.abs(nhi)) + np.maximum(np.abs(clo), np.abs(chi)) + (nhi - nlo)
        assert np.all(np.abs(clo - nlo) <= 1e-13 * scale + 1e-300)
        assert np.all(np.abs(chi - nhi) <= 1e-13 * scale + 1e-300)


def test_sin_cos_extrema_inside_narrow_intervals():
    """Intervals of width 1e-9 around pi/2 (sin peaks) and pi (cos trough): the bounds reach +-1."""
    t = Tape(x, ca.vertcat(ca.sin(x[0]), ca.cos(x[0]), ca.sin(x[0]) * ca.cos(x[0])))
    c = np.array([np.pi / 2, np.pi, -np.pi / 2, 2 * np.pi + np.pi / 2, 1e5 * np.pi])
    lo = np.zeros((c.size, 3))
    hi = np.zeros((c.size, 3))
    lo[:, 0], hi[:, 0] = c - 1e-9, c + 1e-9
    clo, chi = ctape.CompiledTapes({"t": t}).interval("t", lo, hi)
    assert chi[0, 0] == 1.0 and clo[1, 1] == -1.0 and clo[2, 0] == -1.0 and chi[3, 0] == 1.0
    mpmath.mp.dps = 50
    for k in range(c.size):
        for p in np.linspace(lo[k, 0], hi[k, 0], 11):
            assert clo[k, 0] <= mpmath.sin(mpmath.mpf(p)) <= chi[k, 0]
            assert clo[k, 1] <= mpmath.cos(mpmath.mpf(p)) <= chi[k, 1]


@pytest.mark.filterwarnings("ignore:overflow encountered in nextafter")  # nextafter(DBL_MAX, inf) = inf
def test_rounding_steps_are_outward_and_at_most_two_ulps():
    """`up(x) > x` exactly (Fraction), and at most the second neighbouring double; specials handled."""
    rng = np.random.default_rng(0)
    big = np.finfo(float).max
    special = np.array([0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.0, -1.0, 2.0, 0.5, big, -big,
                        np.nextafter(1.0, 0.0), 1e-310, -3e-320])
    xs = np.concatenate([special, rng.normal(size=500) * 10.0 ** rng.integers(-300, 300, 500)])
    up, dn = ctape.round_steps(xs)
    for v, u, d in zip(xs, up, dn, strict=True):
        assert u <= np.nextafter(np.nextafter(v, np.inf), np.inf) and d >= np.nextafter(np.nextafter(v, -np.inf),
                                                                                        -np.inf)
        # strictly outward, exactly (the step past DBL_MAX is inf, which Fraction cannot hold)
        assert np.isinf(u) or Fraction(float(u)) > Fraction(float(v))
        assert np.isinf(d) or Fraction(float(d)) < Fraction(float(v))
    assert up[list(special).index(big)] == np.inf and dn[list(special).index(-big)] == -np.inf
    u, d = ctape.round_steps(np.array([np.inf, -np.inf]))
    assert u[0] == np.inf and d[0] == big and u[1] == -big and d[1] == -np.inf


def test_non_finite_inputs_give_enclosures_not_nan(tape):
    lo = np.array([[np.nan, 0.0, 0.0], [-np.inf, 0.0, 0.0], [0.0, 0.0, 0.0]])
    hi = np.array([[0.1, 0.1, 0.1], [np.inf, 0.1, 0.1], [np.inf, 0.1, 0.1]])
    clo, chi = ctape.CompiledTapes({"t": tape}).interval("t", lo, hi)
    assert not np.isnan(clo).any() and not np.isnan(chi).any()
    assert np.all(clo <= chi)


def test_mixed_ops_and_unknown_op():
    with pytest.raises(ModelError, match="no outward-rounded interval rule"):
        ctape.assemble(Tape(x, ca.tan(x[0])))


def test_pickles_and_batch_independent(tape):
    ev = ctape.CompiledTapes({"t": tape})
    back = pickle.loads(pickle.dumps(ev))
    lo, hi = boxes(70, np.random.default_rng(1), 0.1)   # 70: two full blocks and a partial one
    a = ev.interval("t", lo, hi)
    b = back.interval("t", lo[33:34], hi[33:34])
    assert np.array_equal(a[0][33:34], b[0]) and np.array_equal(a[1][33:34], b[1])


def test_fallback_to_numpy_without_compiler(monkeypatch, tmp_path, tape):
    monkeypatch.setenv("CERTROA_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", "certroa-no-such-compiler")
    monkeypatch.setattr(ctape, "_LIBS", {})
    with pytest.warns(RuntimeWarning, match="numpy replay"):
        ev = ctape.interval_evaluator({"t": tape}, "auto")
    assert ev.backend == "numpy"
    with pytest.raises(ctape.CompileError, match="no C compiler"):
        ctape.interval_evaluator({"t": tape}, "c")
    assert ctape.interval_evaluator({"t": tape}, "numpy").backend == "numpy"


def test_compile_once_into_the_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("CERTROA_CACHE", str(tmp_path))
    monkeypatch.setattr(ctape, "_LIBS", {})
    path = ctape.build()
    assert path.exists() and path.parent == tmp_path / "ctape" and ctape.build() == path


def test_integration_backends_agree():
    """A validated flow of Case I boxes with either backend: the same stops, hulls equal to 1e-12."""
    system = certroa.load_case("case1")
    K = proven("case1", "neural_case1_R1")
    c = np.random.default_rng(4).uniform(-0.8, 0.8, (16, 2))
    s = FlowSettings(t_max=10.0).resolve(system)
    outs = [integrate(TaylorStep(TaylorTapes(system, 4, b)), TargetSet(targets_of(K, system)), c - 0.01, c + 0.01,
                      s) for b in ("c", "numpy")]
    assert np.array_equal(outs[0].reason, outs[1].reason) and np.array_equal(outs[0].steps, outs[1].steps)
    assert np.allclose(outs[0].hull_lo, outs[1].hull_lo, rtol=0, atol=1e-12)
