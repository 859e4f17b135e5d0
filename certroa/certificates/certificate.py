"""Certificates as Regions: a proven quadratic level set -> `QuadraticSublevel` of kind `verified`.

Only a verdict of the production cell test (`Verdict.proven`) makes a region of kind `verified`; a verdict of
another strategy (the mutation tests' broken cell tests) makes a region of kind `reference` holding its claim.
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
from certroa.certificates.verifier import Verdict
from certroa.errors import VerificationError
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
    """`{x^T P x <= verdict.c}`: of kind verified for a production verdict (`verdict.proven`), of kind reference
    (status inconclusive: nothing is proven) for a verified verdict of another cell test; raises unless the
    verdict is `verified`."""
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
    return QuadraticSublevel(P, verdict.c, name=name or method, kind="verified", status="verified", evidence=evidence)


def certify_quadratic(system, P, *, method: str = "quadratic", exclude=None, c_init: float | None = None,
                      c_upper: float | str | None = "sampled", settings: CertificateSettings | None = None,
                      verifier: VerifierSettings | None = None, cell_test=None, name: str | None = None,
                      **overrides) -> QuadraticSublevel:
    """Largest verified sublevel set of `x^T P x` as a Region (see module docstring).

    Args:
        exclude: verified SEP set; default `sep_neighbourhood(system)`.
        c_init: first level of the bisection; default half the bracket `c_upper`, else 4x the largest level
            inside the exclusion.
        c_upper: upper end of the search: "sampled" (the sampled decrease limit `optimised.sampled_level` on
            `bracket_samples` seeded samples: a level above which some sample has `Vdot >= 0`; it only
            bounds the search, nothing sampled is claimed), a number, or None (bracket by doubling).
        settings: `CertificateSettings` (rel_tol, max_calls, bracket_samples, seed, max_cells per verifier call);
            default the system's `[certificate]` settings, so a direct call and `certroa run` use the same numbers.
        verifier: `VerifierSettings` of every call (default `settings.verifier()`).
        cell_test: the verifier's cell-test strategy (default: the production one).
        **overrides: any `CertificateSettings` field, e.g. `rel_tol=0.1`.
    """
    t0 = time.perf_counter()
    st = (settings or CertificateSettings.from_system(system)).override(**overrides)
    settings = st.verifier() if verifier is None else verifier
    rel_tol, bracket_samples, seed = st.rel_tol, st.bracket_samples, st.seed
    P = np.asarray(P, float)
    exclude = sep_neighbourhood(system) if exclude is None else exclude
    t_sep = time.perf_counter() - t0
    cand = QuadraticCandidate(P)
    c_in = level_inside(cand.P, exclude)
    if c_upper == "sampled":
        c_upper = None
        if bracket_samples > 0:
            from certroa.certificates.optimised import sampled_level

            w, lam_max = system.evaluation.window, float(np.linalg.eigvalsh(cand.P)[-1])
            c_max = lam_max * system.n * w * w  # {V <= c_max} covers the window cube
            r_ex = float(np.sqrt(c_in / lam_max))  # a ball inside the exclusion
            c_s = sampled_level(system, cand.P, c_max, int(bracket_samples), np.random.default_rng(seed), r_ex)
            c_upper = c_s if c_s > 4 * c_in * (1 + 2 * rel_tol) else None
    if c_init is None:
        c_init = 0.5 * c_upper if c_upper is not None else 4 * c_in
    res = largest_level(system, cand, c_init=c_init, exclude=exclude, rel_tol=rel_tol, settings=settings,
                        c_upper=c_upper, max_iter=st.max_calls, cell_test=cell_test)
    timings = {"sep_neighbourhood_s": t_sep, "bisection_s": res.time_s,
               "final_verification_s": None if res.verdict is None else res.verdict.time_s}
    search = {"c_upper": c_upper, "c_init": c_init, "rel_tol": rel_tol, "max_cells": settings.max_cells,
              "bracket_samples": bracket_samples, "seed": seed}
    return certificate_region(cand.P, res.verdict, method=method, exclude=exclude, name=name,
                              extra={"history": res.history, "timings": timings, "search": search})


# -- proofs in linearly changed coordinates (certroa.systems.transform, x = T y) ----------------------------
def _gamma(n: int) -> float:
    u = np.finfo(float).eps / 2
    return 2 * (n + 2) * u / (1 - 2 * (n + 2) * u)


def push_exclusion(system_y, exclude: QuadraticSublevel) -> QuadraticSublevel:
    """The x-exclusion `{x^T P_E x <= c_E}` as a verified set in y: `{y^T fl(T^T P_E T) y <= c'}`, with c'
    shrunk so that the set lies inside the exact image `T^-1 E` (float error of the product bounded by
    `gamma_n ||T||^2 ||P_E||`)."""
    T = np.asarray(system_y.meta["linear_change"]["T"])
    Py = T.T @ exclude.P @ T
    Py = 0.5 * (Py + Py.T)
    err = _gamma(T.shape[0]) * np.linalg.norm(np.abs(T), 2) ** 2 * np.linalg.norm(np.abs(exclude.P), 2) * 4
    lam = np.linalg.eigvalsh(Py)[0] * (1 - 1e-9)
    c = exclude.c / (1 + err / lam) * (1 - 1e-12)
    return QuadraticSublevel(Py, c, name=f"{exclude.name}_y", kind="verified", status="verified",
                             evidence={**exclude.evidence, "pushed_to": system_y.name})


def pull_back_quadratic(system_y, P_y: np.ndarray, c: float) -> tuple[np.ndarray, float]:
    """`(P_x, c_x)` with `{x^T P_x x <= c_x}` inside `T {y^T P_y y <= c}` (same set up to a ~1e-12 shrink).

    `P_x = fl(M^T P_y M)`, `M = fl(T^-1)`; the exact map is `T^-1 = (I + G) M`, `||G|| <= field_rel_error`, so
    `|x^T (P_x - T^-T P_y T^-1) x| <= eps |x|^2`, eps = product round-off + `(2 delta + delta^2) ||M||^2 ||P_y||`."""
    M = np.asarray(system_y.meta["linear_change"]["T_inv"])
    delta = float(system_y.meta.get("field_rel_error", 0.0))
    Px = M.T @ P_y @ M
    Px = 0.5 * (Px + Px.T)
    m2, p = np.linalg.norm(np.abs(M), 2) ** 2, np.linalg.norm(np.abs(P_y), 2)
    eps = (4 * _gamma(M.shape[0]) + 2 * delta + delta * delta) * m2 * p * (1 + 1e-9)
    lam = np.linalg.eigvalsh(Px)[0] * (1 - 1e-9)
    if lam <= eps:
        raise VerificationError("pull_back_quadratic: P_x is not safely positive definite; T is too ill-conditioned")
    return Px, float(c) / (1 + eps / (lam - eps)) * (1 - 1e-12)


def pulled_back_region(system_y, P_y: np.ndarray, verdict: Verdict, *, method: str, exclude=None,
                       name: str | None = None) -> QuadraticSublevel:
    """A verdict proven for `y^T P_y y` on `system_y` as a verified x-region `{x^T P_x x <= c_x}` (same set)."""
    region = certificate_region(P_y, verdict, method=method, exclude=exclude, name=name)
    Px, cx = pull_back_quadratic(system_y, P_y, verdict.c)
    ev = {**region.evidence, "coordinates": {"T": system_y.meta["linear_change"]["T"], "level_y": verdict.c,
                                             "field_rel_error": system_y.meta.get("field_rel_error", 0.0)}}
    return QuadraticSublevel(Px, cx, name=region.name, kind=region.kind, status=region.status, evidence=ev)
