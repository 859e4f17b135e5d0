"""Certificates as Regions: a proven quadratic level set -> `QuadraticSublevel` of kind `verified`.

`certify_quadratic` runs `largest_level` (bisection with `verify_level`) for `V = x^T P x` with the verified
SEP neighbourhood excluded, and returns `{x^T P x <= c}` carrying the evidence: method, level, the final
verdict (cells examined/proven/dropped, depth, time), the bisection history, the exclusion used and timings.
It is saved / loaded with `region.save(path)` / `certroa.load_region(path)` (type `quadratic_sublevel`).
"""

from __future__ import annotations

import time

import numpy as np

from certroa.certificates.levels import largest_level
from certroa.certificates.quadratic_candidate import QuadraticCandidate
from certroa.certificates.sep_neighbourhood import sep_neighbourhood
from certroa.certificates.verifier import Verdict, VerifierSettings
from certroa.errors import VerificationError
from certroa.regions import QuadraticSublevel

BOUNDS_USED = ("Lie derivative: min of the Lipschitz bound g(z) + (sup||Hess V|| sup||f|| + sup||grad V|| sup||Df||) "
               "r_2 and the quadratic candidate's direct interval bounds (quadratic part + mean-value remainder, "
               "Taylor remainder with sup||D2f||); f, Df, D2f enclosed by interval replay of the CasADi graph")


def level_inside(P: np.ndarray, exclude: QuadraticSublevel) -> float:
    """Largest c with `{x^T P x <= c}` inside the ellipsoid `exclude` (generalised eigenvalue, shrunk 1e-6)."""
    L = np.linalg.cholesky(P)
    Li = np.linalg.inv(L)
    lam = np.linalg.eigvalsh(Li @ exclude.P @ Li.T)[-1]
    return exclude.c / lam * (1 - 1e-6)


def certificate_region(P: np.ndarray, verdict: Verdict, *, method: str, exclude=None, extra: dict | None = None,
                       name: str | None = None) -> QuadraticSublevel:
    """`{x^T P x <= verdict.c}` of kind verified; raises unless the verdict is `verified`."""
    if verdict is None or not verdict.verified:
        raise VerificationError(f"{method}: no verified level (verdict: "
                                f"{None if verdict is None else verdict.status}); enlarge the verifier budget "
                                "or start the bisection lower (c_init)")
    evidence = {"method": method, "level": verdict.c, "verdict": verdict.evidence(), "bounds_used": BOUNDS_USED,
                "exclusion": None if exclude is None else {"P": exclude.P, "c": exclude.c, **exclude.evidence}}
    evidence.update(extra or {})
    return QuadraticSublevel(P, verdict.c, name=name or method, kind="verified", status="verified", evidence=evidence)


def certify_quadratic(system, P, *, method: str = "quadratic", exclude=None, c_init: float | None = None,
                      rel_tol: float = 0.03, settings: VerifierSettings = VerifierSettings(time_limit=120.0),
                      name: str | None = None) -> QuadraticSublevel:
    """Largest verified sublevel set of `x^T P x` as a Region (see module docstring).

    Args:
        exclude: verified SEP set; default `sep_neighbourhood(system)`.
        c_init: first level of the bisection; default 4x the largest level inside the exclusion.
        rel_tol, settings: passed to `largest_level` / `verify_level`.
    """
    t0 = time.perf_counter()
    P = np.asarray(P, float)
    exclude = sep_neighbourhood(system) if exclude is None else exclude
    t_sep = time.perf_counter() - t0
    cand = QuadraticCandidate(P)
    c_init = 4 * level_inside(cand.P, exclude) if c_init is None else c_init
    res = largest_level(system, cand, c_init=c_init, exclude=exclude, rel_tol=rel_tol, settings=settings)
    timings = {"sep_neighbourhood_s": t_sep, "bisection_s": res.time_s,
               "final_verification_s": None if res.verdict is None else res.verdict.time_s}
    return certificate_region(cand.P, res.verdict, method=method, exclude=exclude, name=name,
                              extra={"history": res.history, "timings": timings})
