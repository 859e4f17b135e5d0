"""Proven targets K for the flow tests: the stored neural certificates carry no proof record (kind reference), so
the verifier re-proves them here (`verify_level` at the stored level and box, the SEP neighbourhood excluded,
about 4 s for Case I) and the region gets the verifier's record; `sep` is the SEP neighbourhood itself."""

from __future__ import annotations

import functools

import certroa
from certroa.certificates import VerifierSettings, sep_neighbourhood, verify_level
from certroa.certificates.neural import NeuralCandidate
from certroa.certificates.neural.region import NeuralSublevel
from certroa.certificates.records import verifier_record


@functools.lru_cache(maxsize=None)
def proven(case: str, stored: str = "sep"):
    """A verified region of `case` with its record: `"sep"`, or the file `tests/data/<stored>.npz` re-proven."""
    system = certroa.load_case(case)
    E = sep_neighbourhood(system)
    if stored == "sep":
        return E
    r = certroa.load_region(f"tests/data/{stored}.npz")
    verdict = verify_level(system, NeuralCandidate(r.net), r.c, exclude=E, domain=(r.lo, r.hi),
                           settings=VerifierSettings(max_cells=300_000))
    assert verdict.proven, verdict.reason
    region = NeuralSublevel(r.net, r.c, r.lo, r.hi, name=f"{case}_neural")
    return NeuralSublevel(r.net, r.c, r.lo, r.hi, name=f"{case}_neural", kind="verified", status="verified",
                          evidence=r.evidence, proof=verifier_record(verdict, region))
