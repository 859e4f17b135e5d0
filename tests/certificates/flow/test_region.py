"""`FlowCertified` and `certify_flow`: one membership rule, save/load, evidence, off-plane volume, determinism
across chunking, chaining, and agreement with the oracle (no proven box contains an unstable state)."""

import numpy as np
import pytest
from proven import proven

import certroa
from certroa.certificates.flow import FlowCertified, FlowSettings, certify_flow
from certroa.errors import ConfigError, VerificationError
from certroa.oracle import SimulationOracle
from certroa.regions import QuadraticSublevel

SETTINGS = FlowSettings(grid=8, max_depth=2, off_plane=1e-3, t_max=40.0, max_boxes=600)


@pytest.fixture(scope="module")
def case1():
    return certroa.load_case("case1")


@pytest.fixture(scope="module")
def neural_k():
    return proven("case1", "neural_case1_R1")


@pytest.fixture(scope="module")
def region(case1, neural_k):
    return certify_flow(case1, neural_k, SETTINGS, slices="all", progress=False)


def test_region_is_verified_and_grows_k(region, neural_k, case1):
    assert region.kind == "verified" and region.status == "verified" and region.n_boxes > 10
    X = np.random.default_rng(0).uniform(-1, 1, (20000, 2))
    inK, inR = neural_k.contains(X), region.contains(X)
    assert np.all(inR[inK]) and inR.sum() > 1.03 * inK.sum()
    ev = region.evidence
    assert ev["settings"] == SETTINGS.resolve(case1).to_dict() and ev["targets"][-1] == "chain"
    assert set(region.boxes) >= {"lo", "hi", "t_entry", "width", "target", "family", "depth"}


def test_one_contains_rule_on_and_off_plane(region):
    """A point is in the region iff it is in K or in some box, whatever its position (no plane rule)."""
    lo, hi = region.boxes["lo"], region.boxes["hi"]
    X = np.random.default_rng(1).uniform(-1, 1, (5000, 2))
    X = np.vstack([X, 0.5 * (lo + hi), lo, hi])           # box centres and corners too
    brute = region.core.contains(X) | np.any(np.all((X[:, None] >= lo[None]) & (X[:, None] <= hi[None]), 2), 1)
    assert np.array_equal(region.contains(X), brute)


def test_off_plane_width_gives_volume():
    system = certroa.load_case("case2")
    K = proven("case2")
    s = FlowSettings(window=0.1, grid=2, max_depth=1, off_plane=2e-3, max_boxes=20, width_limit=0.5)
    R = certify_flow(system, K, s, slices=[(0, 2)], progress=False)
    lo, hi = R.boxes["lo"], R.boxes["hi"]
    assert R.n_boxes > 0 and np.all(hi - lo > 0)          # every proven box has volume in R^4
    assert np.allclose(hi[:, [1, 3]], 2e-3) and np.allclose(lo[:, [1, 3]], -2e-3)
    with pytest.raises(ConfigError, match="off_plane"):
        FlowSettings(off_plane=0.0)


def test_save_load_roundtrip(region, tmp_path):
    path = region.save(tmp_path / "flow.npz")
    back = certroa.load_region(path)
    assert isinstance(back, FlowCertified) and back.n_boxes == region.n_boxes
    X = np.random.default_rng(2).uniform(-1, 1, (3000, 2))
    assert np.array_equal(back.contains(X), region.contains(X))
    assert back.evidence["stats"] == region.evidence["stats"]


def test_result_independent_of_chunking_and_executor(case1, neural_k):
    from concurrent.futures import ThreadPoolExecutor

    base = SETTINGS.replace(max_boxes=250)
    one = certify_flow(case1, neural_k, base, slices="all", progress=False)
    with ThreadPoolExecutor(2) as ex:
        other = certify_flow(case1, neural_k, base.replace(chunk=40), slices="all", progress=False, executor=ex)
    assert one.n_boxes > 10
    for key in ("lo", "hi", "t_entry", "width", "target"):
        assert np.array_equal(other.boxes[key], one.boxes[key])


def test_only_verified_targets(case1):
    fake = QuadraticSublevel(np.eye(2), 0.5, kind="reference", status="inconclusive")
    with pytest.raises(VerificationError, match="not a proven"):
        certify_flow(case1, fake, SETTINGS, progress=False)


def test_chaining_proves_more_and_stays_sound(case1, neural_k, region):
    """Chaining uses boxes of earlier rounds as targets; it proves more boxes than K alone, and no proven
    box holds an oracle-unstable state."""
    alone = certify_flow(case1, neural_k, SETTINGS.replace(chain=False), slices="all", progress=False)
    assert region.n_boxes >= alone.n_boxes
    rng = np.random.default_rng(3)
    lo, hi = region.boxes["lo"], region.boxes["hi"]
    k = rng.integers(0, lo.shape[0], 2000)
    X = rng.uniform(lo[k], hi[k])
    res = SimulationOracle(case1).label(X, safe_region=neural_k)
    assert np.all(res.labels == 1)


def test_chain_target_proves_upstream_box(case1, neural_k):
    """A box whose flow lands inside an already proven box (and not yet in K) is proven through that box."""
    from scipy.integrate import solve_ivp

    from certroa.certificates.flow import TargetSet, TaylorStep, TaylorTapes, integrate, targets_of
    from certroa.certificates.flow.targets import BoxTarget

    step = TaylorStep(TaylorTapes(case1, 4))
    s = FlowSettings(t_max=30.0).resolve(case1)
    c = np.array([0.9, -0.6])
    lo, hi = (c - 0.02)[None], (c + 0.02)[None]
    first = integrate(step, TargetSet(targets_of(neural_k, case1)), lo, hi, s)
    assert first.proven[0] and first.t[0] > 0
    back = solve_ivp(lambda t, x: case1.f(x[None])[0], (0, -1.0), c, rtol=1e-10, atol=1e-12).y[:, -1]
    assert not neural_k.contains(back[None])[0]
    up_lo, up_hi = (back - 0.004)[None], (back + 0.004)[None]
    # entry is tested at step ends: small steps so the enclosure does not jump over the 0.04-wide box
    chained = integrate(step, TargetSet([BoxTarget(lo, hi, name="chain")]), up_lo, up_hi,
                        s.replace(h_max=0.01, h0=0.01))
    assert chained.proven[0] and 0 < chained.t[0] < 2.0 and chained.target[0] == 0
    X = np.random.default_rng(4).uniform(up_lo[0], up_hi[0], (500, 2))
    assert np.all(SimulationOracle(case1).label(X, safe_region=neural_k).labels == 1)
