"""The verifier's excluded set E for the neural certificate (`resolve_exclusion`) and loading without imports."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from certroa.certificates import sep_neighbourhood
from certroa.certificates.neural import NeuralSettings
from certroa.certificates.neural.certify import resolve_exclusion
from certroa.certificates.sep_neighbourhood import lyapunov_matrix
from certroa.errors import ConfigError
from certroa.regions import QuadraticSublevel
from certroa.testing import recorded_exclusion

DATA = Path(__file__).resolve().parents[2] / "data"


def test_quadratic_exclusion_is_a_verified_set_larger_than_the_sep_neighbourhood(cases, rng):
    system = cases["case1"]
    P = lyapunov_matrix(system.A, np.eye(system.n))
    s = NeuralSettings.from_system(system, quadratic_max_cells=500_000)
    E, info = resolve_exclusion(system, None, P, s)  # default setting: "quadratic"
    assert isinstance(E, QuadraticSublevel) and E.kind == "verified" and info["how"] == "quadratic"
    assert np.allclose(np.asarray(info["P"]), E.P) and info["c"] == E.c
    sep = sep_neighbourhood(system)
    X = rng.uniform(-1, 1, (20_000, system.n))
    # E contains the SEP neighbourhood's samples and strictly more
    assert np.all(E.contains(X[sep.contains(X)])) and E.contains(X).sum() > 2 * sep.contains(X).sum()


def test_sep_and_given_exclusions_and_bad_choices(cases):
    system = cases["case1"]
    s = NeuralSettings.from_system(system)
    E, info = resolve_exclusion(system, "sep", None, s)
    assert info["how"] == "sep" and E.kind == "verified"
    E2, info2 = resolve_exclusion(system, E, None, s)
    assert E2 is E and info2["how"] == "given"
    with pytest.raises(ConfigError):
        resolve_exclusion(system, "nearby", None, s)
    with pytest.raises(ConfigError):
        NeuralSettings.from_system(system, exclusion="nearby")
    with pytest.raises(ConfigError, match="warm_start"):
        NeuralSettings.from_system(system, warm_start="optimised")
    with pytest.raises(ConfigError, match="verify_max_cells"):  # budgets are cells, never seconds
        NeuralSettings.from_system(system, verify_max_cells=0)


def test_load_region_finds_neural_sublevel_without_prior_import():
    code = f"import certroa; r = certroa.load_region({str(DATA / 'neural_case1.npz')!r}); print(type(r).__name__)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "NeuralSublevel"


def test_certify_neural_default_path_excludes_the_quadratic_certificate_and_reverifies(cases):
    from certroa.certificates import VerifierSettings, verify_level
    from certroa.certificates.neural import NeuralCandidate, certify_neural

    system = cases["case1"]
    out = certify_neural(system, R=0.5, training="lyapunov", widths=(8, 8), steps=200, warm_steps=150, samples=1024,
                         sphere_samples=256, cegis_rounds=1, levels=3, verify_max_cells=200_000,
                         quadratic_max_cells=500_000, falsify_samples=20_000, R_rounds=0, progress=False)
    assert out.kind == "verified" and out.evidence["members"] == ["neural", "warm start"], out.evidence
    region = out.members[0]  # S of S ∪ E
    assert region.proof.claim["candidate"]["bounds"] == "crown"  # the default bounds, named by the record
    info = region.evidence["exclude"]
    assert info["how"] == "quadratic" and info["type"] == "quadratic_sublevel"
    assert region.kind == "verified", region.evidence["history"]
    E = recorded_exclusion(region)  # from the region's proof record, with the exclusion's own record
    assert np.array_equal(E.P, QuadraticSublevel(np.asarray(info["P"]), info["c"]).P) and E.c == info["c"]
    v = verify_level(system, NeuralCandidate(region.net), region.c, exclude=E, domain=(region.lo, region.hi),
                     settings=VerifierSettings(max_cells=1_000_000, roundoff=1e-9))
    assert v.verified, v.reason


def test_tight_domain_box_is_proven_or_replaced(cases):
    # the stored Case I certificate at half its level (a set well inside [-R, R]^n, also proven): a box cut
    # through the set cannot be proven (V > c fails on its faces), so the verdict says domain_boundary;
    # LevelRays' box contains the set and is proven; at the full level (the set touches the sphere) LevelRays
    # gives none and _verify uses [-R, R]^n
    import certroa
    from certroa.certificates import VerifierSettings, verify_level
    from certroa.certificates.neural import NeuralCandidate
    from certroa.certificates.neural.certify import LevelRays, _verify

    system = cases["case1"]
    region = certroa.load_region(DATA / "neural_case1_R1.npz")
    cand, c, R = NeuralCandidate(region.net), 0.5 * region.c, region.evidence["R"]
    E = sep_neighbourhood(system)
    vs = VerifierSettings(max_cells=300_000, roundoff=1e-9)
    rng = np.random.default_rng(0)
    lo, hi = LevelRays(cand, R, rng).box(c, 1.2)
    assert np.all(hi < R)
    X = rng.uniform(-R, R, (200_000, 2))
    inside = X[cand.value(X) <= c]
    assert np.all((inside >= lo) & (inside <= hi))  # the sampled extent holds every sampled state of the set
    cut = verify_level(system, cand, c, exclude=E, domain=(0.5 * lo, 0.5 * hi), settings=vs)
    assert cut.status == "inconclusive" and cut.domain_boundary
    v, box = _verify(system, cand, c, E, R, vs, rays=LevelRays(cand, R, np.random.default_rng(0)))
    assert v.verified and not v.domain_boundary and np.all(box[1] < R)  # the tight box, proven
    assert LevelRays(cand, R, rng).box(region.c, 1.2) is None
    v_full, box_full = _verify(system, cand, region.c, E, R, vs, rays=LevelRays(cand, R, np.random.default_rng(0)))
    assert v_full.verified and np.all(box_full[1] == R)
