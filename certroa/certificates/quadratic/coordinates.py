"""Quadratic proofs in linearly changed coordinates (`certroa.systems.transform.linear_change`, x = T y).

A proof for `y^T P_y y` on the y-system carries over to x: `push_exclusion` maps the x-exclusion set into y,
`pull_back_quadratic` maps the proven y-ellipsoid back to an x-ellipsoid inside it (round-off of T, T^-1 and the
products bounded), and `pulled_back_region` makes the x-region from a y-verdict.

Records (issue #14): the pushed exclusion carries a "linear_image" record for the y-system whose child is the
x-set's record; the pulled-back region a "verifier" record for the x-system (the parent's fingerprint) whose claim
adds the coordinates (T, T^-1, field_rel_error, the y-system's fingerprint).  `certroa recheck` re-runs the
verifier in y and recomputes both maps.
"""

from __future__ import annotations

import numpy as np

from certroa.certificates.quadratic.certify import BOUNDS_USED
from certroa.certificates.records import verifier_record
from certroa.certificates.verifier import Verdict
from certroa.errors import VerificationError
from certroa.regions import QuadraticSublevel
from certroa.regions.proof import ProofRecord, subject_digest
from certroa.regions.proof_kinds import region_state
from certroa.regions.trust import check


def _gamma(n: int) -> float:
    u = np.finfo(float).eps / 2
    return 2 * (n + 2) * u / (1 - 2 * (n + 2) * u)


def push_exclusion(system_y, exclude: QuadraticSublevel) -> QuadraticSublevel:
    """The x-exclusion `{x^T P_E x <= c_E}` as a verified set in y: `{y^T fl(T^T P_E T) y <= c'}`, with c'
    shrunk so that the set lies inside the exact image `T^-1 E` (float error of the product bounded by
    `gamma_n ||T||^2 ||P_E||`)."""
    lin = system_y.meta["linear_change"]
    res = check(exclude)
    if exclude.kind != "verified" or not res.ok or exclude.proof.system != lin.get("parent_fingerprint"):
        raise VerificationError(f"push_exclusion: {exclude.name!r} is not a proven set of the parent system "
                                f"({res.reason if not res.ok else 'kind ' + exclude.kind + ' or another system'}); "
                                "push a set a certroa prover made for it (e.g. sep_neighbourhood)")
    Py, c = pushed_quadratic(lin["T"], exclude.P, exclude.c)
    ev = {**exclude.evidence, "pushed_to": system_y.name}
    claim = {"statement": "the image y = T^-1 x of a proven subset of the x-system's region of attraction, shrunk "
                          "to lie inside the exact image, is a proven subset of the y-system's",
             "T": lin["T"], "T_inv": lin["T_inv"], "source_system": exclude.proof.system,
             "source": {"type": exclude.type_name, "subject": subject_digest(exclude), "state": region_state(exclude)}}
    rec = ProofRecord("linear_image", system_y.fingerprint, subject_digest(QuadraticSublevel(Py, c)), claim, {},
                      (exclude.proof,))
    return QuadraticSublevel(Py, c, name=f"{exclude.name}_y", kind="verified", status="verified", evidence=ev,
                             proof=rec)


def pushed_quadratic(T, P: np.ndarray, c: float) -> tuple[np.ndarray, float]:
    """`(P_y, c')`: `{y^T P_y y <= c'}` inside the exact image of `{x^T P x <= c}` under `y = T^-1 x`."""
    T = np.asarray(T, float)
    Py = T.T @ np.asarray(P, float) @ T
    Py = 0.5 * (Py + Py.T)
    err = _gamma(T.shape[0]) * np.linalg.norm(np.abs(T), 2) ** 2 * np.linalg.norm(np.abs(P), 2) * 4
    lam = np.linalg.eigvalsh(Py)[0] * (1 - 1e-9)
    return Py, float(c) / (1 + err / lam) * (1 - 1e-12)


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
    """A verdict proven for `y^T P_y y` on `system_y` as a verified x-region `{x^T P_x x <= c_x}` (same set), with
    the verdict's record for the x-system (module docstring); VerificationError unless the verdict is a verified
    production one for this P_y on a box holding all of its set."""
    if verdict is None or not verdict.verified:
        raise VerificationError(f"{method}: no verified level (verdict: {None if verdict is None else verdict.status})")
    if verdict.candidate is None or verdict.candidate.get("type") != "quadratic" or not np.array_equal(
            np.asarray(verdict.candidate["P"]), 0.5 * (np.asarray(P_y, float) + np.asarray(P_y, float).T)):
        raise VerificationError(f"{method}: the verdict is not about y^T P_y y")
    if not verdict.domain["contains_sublevel"]:
        raise VerificationError(f"{method}: the verdict proves the level only on a box that does not hold all of "
                                "{y^T P_y y <= c}; verify without domain= (the candidate's own box)")
    Px, cx = pull_back_quadratic(system_y, P_y, verdict.c)
    ev = {"method": method, "level": cx, "verdict": verdict.evidence(), "bounds_used": BOUNDS_USED,
          "exclusion": None if exclude is None else {"P": exclude.P, "c": exclude.c, **exclude.evidence},
          "coordinates": {"T": system_y.meta["linear_change"]["T"], "level_y": verdict.c,
                          "field_rel_error": system_y.meta.get("field_rel_error", 0.0)}}
    name = name or method
    if not verdict.proven:
        return QuadraticSublevel(Px, cx, name=name, evidence={**ev, "strategy": verdict.strategy})
    rec = verifier_record(verdict, QuadraticSublevel(Px, cx))
    return QuadraticSublevel(Px, cx, name=name, kind="verified", status="verified", evidence=ev, proof=rec)
