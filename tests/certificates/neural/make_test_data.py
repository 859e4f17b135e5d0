"""Regenerate the small verified neural certificates under tests/data/ (not a test; run by hand).

    OPENBLAS_NUM_THREADS=1 python tests/certificates/neural/make_test_data.py [case1 case2 case3]

case1 is a full `certify_neural` run with a small network; case2 and case3 are the warm-started network only
(8 + 8 tanh units fitted to the linearisation's quadratic Lyapunov function) at 0.9 x its sampled minimum on
the sphere of radius R, verified once here: full CEGIS runs in 4-D / 6-D take too long for test data.  The
tests re-verify every stored level with the shared verifier and check it against the oracle, so nothing
here is trusted.
"""

import sys
from pathlib import Path

import numpy as np

import certroa
from certroa.certificates.neural import NeuralCandidate, NeuralSettings, NeuralSublevel, Trainer, certify_neural
from certroa.certificates.neural.train import sphere_samples
from certroa.certificates.sep_neighbourhood import lyapunov_matrix, sep_neighbourhood
from certroa.certificates.verifier import VerifierSettings, verify_level

OUT = Path(__file__).resolve().parents[2] / "data"
RADIUS = {"case1": 0.5, "case2": 0.3, "case3": 0.2}


def warm_only(name: str) -> NeuralSublevel | None:
    system, R = certroa.load_case(name), RADIUS[name]
    s = NeuralSettings.for_system(system, R=R, widths=(8, 8), warm_steps=400, samples=4096, seed=0)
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


if __name__ == "__main__":
    for name in sys.argv[1:] or list(RADIUS):
        if name == "case1":
            region = certify_neural(certroa.load_case(name), R=0.5, widths=(8, 8), steps=600, warm_steps=200,
                                    samples=4096, cegis_rounds=3, levels=6, verify_time_limit=60.0, progress=False)
            region = region if region.kind == "verified" else None
        else:
            region = warm_only(name)
        if region is not None:
            region.save(OUT / f"neural_{name}.npz")
