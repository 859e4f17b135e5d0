"""Regenerate the small verified neural certificates under tests/data/ (not a test; run by hand).

    python tests/certificates/neural/make_test_data.py [case1 case2 case3]

Small networks and short training keep the files tiny and the re-verification in the tests fast; the
tests re-verify every stored level with the shared verifier and check it against the oracle, so nothing
here is trusted.
"""

import sys
from pathlib import Path

import certroa
from certroa.certificates.neural import certify_neural

SMALL = {"case1": dict(R=0.5, widths=(8, 8)), "case2": dict(R=0.3, widths=(8, 8)),
         "case3": dict(R=0.2, widths=(8, 8))}
OUT = Path(__file__).resolve().parents[2] / "data"

if __name__ == "__main__":
    names = sys.argv[1:] or list(SMALL)
    for name in names:
        # short verifier calls: the tests re-verify the stored level, so it must verify quickly
        region = certify_neural(certroa.load_case(name), steps=600, warm_steps=200, samples=4096, cegis_rounds=3,
                                levels=6, verify_time_limit=60.0, progress=False, **SMALL[name])
        print(name, region.status, region.c, region.evidence["verify_time_s"])
        if region.kind == "verified":
            region.save(OUT / f"neural_{name}.npz")
