"""The neural certificate against the certifier contract and against a deliberately broken network.

The stored certificates under tests/data/ (made by make_test_data.py, small networks; stored as claims, kind
reference) are re-verified here by the shared verifier (nothing stored is trusted), get the record of that
verdict, then pass `certroa.testing.check_certifier`: 10^4 uniform
states of each region and 2000 next to its boundary all labelled stable by the simulation oracle (whose early
exit uses only the independent SEP neighbourhood), `Vdot < 0` at those outside the exclusion, round trip.
"""

from pathlib import Path

import numpy as np
import pytest

import certroa
from certroa.certificates import (
    QuadraticCandidate,
    VerifierSettings,
    certificate_region,
    sep_neighbourhood,
    verify_level,
)
from certroa.certificates.neural import NeuralCandidate, NeuralSublevel
from certroa.certificates.neural.network import NetworkArrays
from certroa.certificates.records import verifier_record
from certroa.regions import QuadraticSublevel
from certroa.testing import check_certifier

DATA = Path(__file__).resolve().parents[2] / "data"


def _load(name) -> NeuralSublevel:
    region = certroa.load_region(DATA / f"neural_{name}.npz")
    # stored as a claim (kind reference): files made before proof records; the test re-verifies them
    assert isinstance(region, NeuralSublevel) and region.kind == "reference"
    return region


def _exclusion(system, region):
    """The set E the stored certificate was verified with, itself re-verified here (a quadratic certificate
    must prove its own decrease outside the SEP neighbourhood), else the SEP neighbourhood."""
    info = region.evidence.get("exclude") or {}
    if info.get("type") != "quadratic_sublevel":
        return sep_neighbourhood(system)
    P = QuadraticSublevel(np.asarray(info["P"]), info["c"]).P
    v = verify_level(system, QuadraticCandidate(P), float(info["c"]), exclude=sep_neighbourhood(system),
                     settings=VerifierSettings(max_cells=2_000_000))
    assert v.verified, f"stored exclusion does not verify: {v.reason}"
    return certificate_region(P, v, method="stored exclusion")


# Every case with a stored verified neural certificate (make_test_data.py); case2 was verified with the quadratic
# exclusion (re-verified here too).  case1_R1: the Case I default of `certroa run` (R = 1.0, 16-16 network, made by
# `python benchmarks/neural.py --configs case1:wide`).  case2_R08: Case II, R = 0.8, 8-8 network, optimised-quadratic
# warm start and exclusion, level 0.505 (33.1 % of the slice windows; benchmarks/results/neural.md).
# case3_R01: Case III, R = 0.1, 8-8 network, 2 CEGIS rounds, verified at the sampled sphere level 0.0463 (the
# largest radius verified in 6-D; the set lies inside its quadratic exclusion, benchmarks/results/neural.md).
# case1_zubov: Case I, the Zubov preset of issue 17 (R = 1.5, 32-32 network, 3000 steps, level 1.290: 68.2 % of the
# window, 0.907 of the true ROA; benchmarks/results/neural_issue17.md).
STORED = [("case1", "case1"), ("case2", "case2"), ("case1", "case1_R1"), ("case2", "case2_R08"),
          ("case3", "case3_R01"), ("case1", "case1_zubov")]
_SLOW = {"case2", "case2_R08", "case3_R01"}  # 30-60 s each (n = 4, 6 re-verification): the slow half of the suite


@pytest.mark.parametrize(("case", "name"), [pytest.param(*s, marks=pytest.mark.slow) if s[1] in _SLOW else s
                                            for s in STORED])
def test_stored_certificate_reverifies_and_passes_the_contract(cases, case, name):
    system, region = cases[case], _load(name)
    E = _exclusion(system, region)
    # the default cell bounds (crown): fewer cells than the Taylor models (benchmarks/results/neural_issue17.md)
    verdict = verify_level(system, NeuralCandidate(region.net, bounds="crown"), region.c, exclude=E,
                           domain=(region.lo, region.hi), settings=VerifierSettings(max_cells=2_000_000, roundoff=1e-9))
    assert verdict.proven, verdict.reason
    region = NeuralSublevel(region.net, region.c, region.lo, region.hi, name=region.name, kind="verified",
                            status="verified", evidence=region.evidence, proof=verifier_record(verdict, region))
    report = check_certifier(system, region, n=10_000, seed=0, exclude=E)
    assert report.labels.shape == (12_000,) and report.lie is not None  # some lie inside E entirely


def _with_slab(net: NetworkArrays, u, s1, s2, k, A) -> NetworkArrays:
    """phi' = [phi; A (tanh(k(u.x - s1)) - tanh(k(u.x - s2)))] (up to a near-linear middle layer), so
    V' = V + (slab(x) - slab(0))^2: a ridge across the set along which V' rises steeply."""
    u = np.asarray(u, float)
    Ws, bs = list(net.Ws), list(net.bs)
    W0 = np.vstack([Ws[0], k * u, k * u])
    b0 = np.concatenate([bs[0], [-k * s1, -k * s2]])
    newW, newb = [W0], [b0]
    for W, b in zip(Ws[1:-1], bs[1:-1], strict=True):
        newW.append(np.block([[W, np.zeros((W.shape[0], 2))], [np.zeros((2, W.shape[1])), 0.1 * np.eye(2)]]))
        newb.append(np.concatenate([b, [0.0, 0.0]]))
    WL = Ws[-1]
    last = [[WL, np.zeros((WL.shape[0], 2))], [np.zeros((1, WL.shape[1])), A / 0.1 * np.array([[1, -1]])]]
    newW.append(np.block(last))
    newb.append(np.concatenate([bs[-1], [0.0]]))
    return NetworkArrays(tuple(newW), tuple(newb), net.eps)


def test_verifier_rejects_network_with_increasing_bump(cases, rng):
    system, region = cases["case1"], _load("case1")
    c = region.c
    broken = _with_slab(region.net, [1.0, 0.0], 0.1, 0.15, k=40.0, A=0.3 * np.sqrt(c))
    # premise, by sampling: the broken V really increases somewhere inside its claimed set
    X = rng.uniform(region.lo, region.hi, (200_000, 2))
    X = X[broken.value(X) <= c]
    vdot = np.einsum("mi,mi->m", broken.grad(X), system.f(X))
    assert X.shape[0] > 1000 and np.any(vdot > 0)
    verdict = verify_level(system, NeuralCandidate(broken), c, exclude=sep_neighbourhood(system),
                           domain=(region.lo, region.hi), settings=VerifierSettings(max_cells=2_000_000))
    assert verdict.status == "refuted"
    cex = verdict.counterexamples
    assert cex.shape[0] > 0 and np.all(broken.value(cex) <= c)
    assert np.all((cex[:, 0] > 0.0) & (cex[:, 0] < 0.3))  # found at the ridge, where the bump was put
    assert np.all(np.einsum("mi,mi->m", broken.grad(cex), system.f(cex)) >= 0)
