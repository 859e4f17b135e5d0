"""Regenerate the small verified neural certificates under tests/data/ (not a test; run by hand).

    OPENBLAS_NUM_THREADS=1 python tests/certificates/neural/make_test_data.py [case1 case2 case3]

case1 is a full `certify_neural` run with a small network.  case2 / case3 take a verified `NeuralSublevel`
made by `certify_neural` with the default quadratic exclusion (a file given as `case2=PATH`, e.g. from
benchmarks/neural.py), and store it at the largest of a few levels `<= its level` that re-verifies within
`TEST_TIME` seconds (tests must stay fast); the exclusion (P, c) travels in the evidence and is re-verified by
the test.  Without a file, the warm-started network only (8 + 8 tanh units) is tried with the SEP
neighbourhood, as before.  The
tests re-verify every stored level with the shared verifier and check it against the oracle, so nothing
here is trusted.
"""

import sys
from pathlib import Path

import numpy as np

import certroa
from certroa.certificates import VerifierSettings, verify_level
from certroa.certificates.neural import NeuralCandidate, NeuralSettings, NeuralSublevel, Trainer, certify_neural
from certroa.certificates.neural.train import sphere_samples
from certroa.certificates.sep_neighbourhood import lyapunov_matrix, sep_neighbourhood

OUT = Path(__file__).resolve().parents[2] / "data"
RADIUS = {"case1": 0.5, "case2": 0.3, "case3": 0.2}


def warm_only(name: str) -> NeuralSublevel | None:
    system, R = certroa.load_case(name), RADIUS[name]
    s = NeuralSettings.from_system(system, R=R, widths=(8, 8), warm_steps=400, samples=4096, seed=0)
    net = Trainer(system, s, lyapunov_matrix(system.A, np.eye(system.n)), progress=False).net.arrays()
    cand = NeuralCandidate(net)
    c = 0.9 * float(cand.value(sphere_samples(np.random.default_rng(0), 20000, system.n, R)).min())
    lo, hi = -R * np.ones(system.n), R * np.ones(system.n)
    v = verify_level(system, cand, c, exclude=sep_neighbourhood(system), domain=(lo, hi),
                     settings=VerifierSettings(roundoff=1e-9))
    print(name, v.status, v.reason, v.n_cells, v.time_s)
    if not v.verified:
        return None
    return NeuralSublevel(net, c, lo, hi, name=f"{name}_neural_test", evidence={"level": c, "R": R, "widths": [8, 8]})


TEST_CELLS = 2_000_000  # the budget tests/certificates/neural/test_neural_soundness.py re-verifies with


def from_run(name: str, path: str) -> NeuralSublevel | None:
    from certroa.certificates.neural.certify import resolve_exclusion
    from certroa.regions import QuadraticSublevel

    system, run = certroa.load_case(name), certroa.load_region(path)
    info = run.evidence["exclude"]
    E = QuadraticSublevel(np.asarray(info["P"]), info["c"])
    cand = NeuralCandidate(run.net)
    for f in (1.0, 0.8, 0.6, 0.4):
        c = f * run.c
        v = verify_level(system, cand, c, exclude=E, domain=(run.lo, run.hi),
                         settings=VerifierSettings(roundoff=1e-9, max_cells=TEST_CELLS))
        print(name, f, c, v.status, v.reason, v.n_cells, v.time_s)
        if v.verified:
            _, desc = resolve_exclusion(system, E, None, NeuralSettings())
            return NeuralSublevel(run.net, c, run.lo, run.hi, name=f"{name}_neural_test",
                                  evidence={"level": c, "R": run.evidence["R"], "widths": run.evidence["widths"],
                                            "exclude": desc, "source_level": run.c})
    return None


if __name__ == "__main__":
    for arg in sys.argv[1:] or list(RADIUS):
        name, _, path = arg.partition("=")
        if path:
            region = from_run(name, path)
        elif name == "case1":
            region = certify_neural(certroa.load_case(name), R=0.5, training="lyapunov", widths=(8, 8), steps=600,
                                    warm_steps=200,
                                    samples=4096, cegis_rounds=3, levels=6, verify_max_cells=300_000, progress=False)
            region = region if region.kind == "verified" else None
        else:
            region = warm_only(name)
        if region is not None:
            region.save(OUT / f"neural_{name}.npz")
