"""Certificates as Regions: a proven quadratic level set -> `QuadraticSublevel` of kind `verified`.

Only a verdict of the production cell test (`Verdict.proven`) makes a region of kind `verified`, with the proof
record of the verdict (`certificates.records.verifier_record`, which refuses a region that is not the set the
verdict proved, e.g. from a verdict on a box D that does not hold all of `{x^T P x <= c}`); a verdict of another
strategy (the mutation tests' broken cell tests) makes a region of kind `reference` holding its claim.
`certify_quadratic` runs `largest_level` (bisection with `verify_level`) for `V = x^T P x` with the verified
SEP neighbourhood excluded, and returns `{x^T P x <= c}` carrying the evidence: method, level, the final
verdict (cells examined/proven/dropped, depth, time), the bisection history, the exclusion used and timings.
It is saved / loaded with `region.save(path)` / `certroa.load_region(path)` (type `quadratic_sublevel`).
"""

from __future__ import annotations

import time

import numpy as np

from certroa.certificates.levels import largest_level
from certroa.certificates.quadratic.bracket import decrease_limit
from certroa.certificates.quadratic.candidate import QuadraticCandidate
from certroa.certificates.quadratic.optimised import sampled_level
from certroa.certificates.records import verifier_record
from certroa.certificates.sep_neighbourhood import sep_neighbourhood
from certroa.certificates.verifier import Verdict
from certroa.errors import ConfigError, VerificationError
from certroa.regions import QuadraticSublevel
from certroa.settings import CertificateSettings, VerifierSettings

BOUNDS_USED = ("Lie derivative: min of the Lipschitz bound g(z) + (sup||Hess V|| sup||f|| + sup||grad V|| sup||Df||) "
               "r_2 and the quadratic candidate's direct interval bounds (quadratic part + mean-value remainder, "
               "Taylor remainder with sup||D2f||, second-order Taylor form of g with interval Hess g); "
               "cells contracted to cell ∩ {V <= c}; f, Df, D2f enclosed by interval replay of the CasADi graph")


def level_inside(P: np.ndarray, exclude: QuadraticSublevel) -> float:
    """Largest c with `{x^T P x <= c}` inside the ellipsoid `exclude` (generalised eigenvalue, shrunk 1e-6)."""
    L = np.linalg.cholesky(P)
    Li = np.linalg.inv(L)
    lam = np.linalg.eigvalsh(Li @ exclude.P @ Li.T)[-1]
    return exclude.c / lam * (1 - 1e-6)


def certificate_region(P: np.ndarray, verdict: Verdict, *, method: str, exclude=None, extra: dict | None = None,
                       name: str | None = None) -> QuadraticSublevel:
    """`{x^T P x <= verdict.c}`: of kind verified for a production verdict (`verdict.proven`), with its proof record,
    of kind reference (status inconclusive: nothing is proven) for a verified verdict of another cell test; raises
    VerificationError unless the verdict is `verified` and about this P on a box holding all of the set."""
    if verdict is None or not verdict.verified:
        raise VerificationError(f"{method}: no verified level (verdict: "
                                f"{None if verdict is None else verdict.status}); enlarge the verifier budget "
                                "or start the bisection lower (c_init)")
    evidence = {"method": method, "level": verdict.c, "verdict": verdict.evidence(), "bounds_used": BOUNDS_USED,
                "exclusion": None if exclude is None else {"P": exclude.P, "c": exclude.c, **exclude.evidence}}
    evidence.update(extra or {})
    if not verdict.proven:
        return QuadraticSublevel(P, verdict.c, name=name or method, kind="reference", status="inconclusive",
                                 evidence={**evidence, "strategy": verdict.strategy})
    region = QuadraticSublevel(P, verdict.c, name=name or method, evidence=evidence)
    return QuadraticSublevel(P, verdict.c, name=name or method, kind="verified", status="verified", evidence=evidence,
                             proof=verifier_record(verdict, region))


def certify_quadratic(system, P, *, method: str = "quadratic", exclude=None, c_init: float | None = None,
                      c_upper: float | str | None = "sampled", settings: CertificateSettings | None = None,
                      verifier: VerifierSettings | None = None, cell_test=None, name: str | None = None,
                      executor=None, refine: bool = True, **overrides) -> QuadraticSublevel:
    """Largest verified sublevel set of `x^T P x` as a Region (see module docstring).

    Args:
        exclude: verified SEP set; default `sep_neighbourhood(system)`.
        c_init: first level of the bisection; default half the bracket `c_upper`, else 4x the largest level
            inside the exclusion.
        c_upper: upper end of the search: "sampled" (the sampled decrease limit `optimised.sampled_level` on
            `bracket_samples` seeded samples: a level above which some sample has `Vdot >= 0`; it only
            bounds the search, nothing sampled is claimed), a number, or None (bracket by doubling).
        refine: with c_upper "sampled", tighten it by local minimisations of V subject to `Vdot >= 0`
            (`bracket.decrease_limit`; again only the search is bounded); where a state is found, the
            bisection starts at `c_upper / (1 + 2 rel_tol)` instead of half the bracket (measured on Case III:
            2 verifier calls instead of 6 and 4, benchmarks/results/flow.md, Session 10).
        settings: `CertificateSettings` (rel_tol, max_calls, bracket_samples, seed, max_cells per verifier call);
            default the system's `[certificate]` settings, so a direct call and `certroa run` use the same numbers.
        verifier: `VerifierSettings` of every call (default `settings.verifier()`).
        cell_test: the verifier's cell-test strategy (default: the production one).
        executor: a `concurrent.futures.Executor` for the verifier's cells (`certroa.executors`; None: this
            process); the region is the serial one.
        **overrides: any `CertificateSettings` field, e.g. `rel_tol=0.1`.
    """
    t0 = time.perf_counter()
    if settings is not None and not isinstance(settings, CertificateSettings):
        raise ConfigError(f"settings must be CertificateSettings, got {type(settings).__name__} (the settings of "
                          "each verifier call go to verifier=)")
    st = (settings or CertificateSettings.from_system(system)).override(**overrides)
    settings = st.verifier() if verifier is None else verifier
    rel_tol, bracket_samples, seed = st.rel_tol, st.bracket_samples, st.seed
    P = np.asarray(P, float)
    exclude = sep_neighbourhood(system) if exclude is None else exclude
    t_sep = time.perf_counter() - t0
    cand = QuadraticCandidate(P)
    c_in = level_inside(cand.P, exclude)
    c_sampled, x_fail = None, None
    if c_upper == "sampled":
        c_upper = None
        if bracket_samples > 0:
            w, lam_max = system.evaluation.window, float(np.linalg.eigvalsh(cand.P)[-1])
            c_max = lam_max * system.n * w * w  # {V <= c_max} covers the window cube
            r_ex = float(np.sqrt(c_in / lam_max))  # a ball inside the exclusion
            c_s = sampled_level(system, cand.P, c_max, int(bracket_samples), np.random.default_rng(seed), r_ex)
            c_sampled = c_s
            if refine:
                c_s, x_fail = decrease_limit(system, cand.P, c_s, exclude, np.random.default_rng([seed, 1]))
            c_upper = c_s if c_s > 4 * c_in * (1 + 2 * rel_tol) else None
            x_fail = x_fail if c_upper is not None else None
    if c_init is None:
        tight = x_fail is not None  # a state with Vdot >= 0 at the bracket: the limit is just below it
        c_init = (c_upper / (1 + 2 * rel_tol) if tight else 0.5 * c_upper) if c_upper is not None else 4 * c_in
    res = largest_level(system, cand, c_init=c_init, exclude=exclude, rel_tol=rel_tol, settings=settings,
                        c_upper=c_upper, max_iter=st.max_calls, cell_test=cell_test,
                        executor=executor)
    timings = {"sep_neighbourhood_s": t_sep, "bisection_s": res.time_s,
               "final_verification_s": None if res.verdict is None else res.verdict.time_s}
    search = {"c_upper": c_upper, "c_sampled": c_sampled, "refine": bool(refine),
              "decrease_fails_at": None if x_fail is None else x_fail.tolist(), "c_init": c_init, "rel_tol": rel_tol,
              "max_cells": settings.max_cells, "bracket_samples": bracket_samples, "seed": seed}
    return certificate_region(cand.P, res.verdict, method=method, exclude=exclude, name=name,
                              extra={"history": res.history, "timings": timings, "search": search})
