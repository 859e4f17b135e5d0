"""`certroa.verify(system, V, level=None, domain=None)`: check any user's Lyapunov function with the sound verifier.

    res = certroa.verify(system, "x1^2 + x1*x2 + 2*x2^2", level=0.3)      # one level
    res = certroa.verify(system, V)                                       # the largest level it proves
    res.status, res.level, res.counterexample, res.region                 # verified | refuted | inconclusive

Claim of `verified` at level c: with D the domain box and E the verified SEP ellipsoid (`sep_neighbourhood`),
the verifier proved `V > c` on the faces of D and `grad V . f < 0` on `{x in D : V(x) <= c} \\ E`; then
`{x in D : V(x) <= c}` lies in the region of attraction (`certificates/verifier.py`).  The set is returned as an
`ExpressionSublevel` of kind `verified` with an "expression" proof record (`certificates.records`).  D is the given
box, or the case's evaluation window `[-w, w]^n`.  On a system in linear coordinates (`linear_change`, x = T y)
V and D are in y and the region maps states by `y = T^-1 x` (`coords = T`): it is the set in x.

`refuted` comes with a counterexample state x: in D, outside E, `V(x) <= c` and `grad V(x) . f(x) >= 0`, both
re-checked by interval evaluation at x (rigorous; a verifier counterexample that fails the re-check gives
`inconclusive`).  Such an x refutes the *decrease claim* at level c; it need not be outside the ROA (a V can
fail on states that are stable).

Largest level (`level=None`): a geometric bisection on `c - V(0)`, bracketed from above by a sampled limit
(`bracket_samples` seeded samples: the smallest V at a sample with `Vdot >= 0` outside E, and the smallest V at a
sample of D's faces, above which the face check must fail).  The bracket only bounds the search; every level
returned was proven.  Status: verified if some level was; else that of the lowest level tried.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from certroa.certificates.expression.candidate import ExpressionCandidate
from certroa.certificates.expression.region import ExpressionSublevel
from certroa.certificates.records import verifier_record
from certroa.certificates.verifier import Verdict, verify_level
from certroa.errors import ConfigError
from certroa.settings.expression import ExpressionSettings

EXIT_CODES = {"verified": 0, "refuted": 1, "inconclusive": 3}


@dataclass
class VerifyResult:
    """Outcome of `verify_expression` (module docstring).

    Attributes:
        status: "verified", "refuted" or "inconclusive".
        level: the proven level (verified), else the level asked / the lowest level tried.
        counterexample: `(n,)` state refuting the decrease at `counterexample_level` (rigorously re-checked), or
            None.  In a largest-level search that proved a level, it refutes a level above the proven one.
        counterexample_level: the level that counterexample refutes.
        reason: why (the verifier's reason of the deciding call).
        domain: `(lo, hi)` the domain box D.
        region: the set `{x in D : V <= level}`: kind verified when proven, else kind reference.
        verdict: the verifier's verdict of the deciding call.
        history: `[(c, status, seconds), ...]` of every verifier call.
    """

    status: str
    level: float
    counterexample: np.ndarray | None
    counterexample_level: float | None
    reason: str
    domain: tuple
    region: ExpressionSublevel
    verdict: Verdict | None
    history: list = field(default_factory=list)
    time_s: float = 0.0
    cpu_s: float = 0.0

    @property
    def verified(self) -> bool:
        return self.status == "verified"

    @property
    def exit_code(self) -> int:
        """CLI exit code: 0 verified, 1 refuted, 3 inconclusive."""
        return EXIT_CODES[self.status]


def resolve_domain(system, domain) -> tuple[np.ndarray, np.ndarray]:
    """The domain box D: None -> the evaluation window `[-w, w]^n`; a number W -> `[-W, W]^n`; `(lo, hi)`; a Box."""
    n = system.n
    if domain is None:
        domain = system.evaluation.window
    if hasattr(domain, "lo") and hasattr(domain, "hi"):
        lo, hi = domain.lo, domain.hi
    elif np.ndim(domain) == 0:
        lo, hi = -float(domain) * np.ones(n), float(domain) * np.ones(n)
    else:
        lo, hi = domain
    lo, hi = np.asarray(lo, float).reshape(-1), np.asarray(hi, float).reshape(-1)
    if lo.shape != (n,) or hi.shape != (n,) or not np.all(lo < hi) or not np.all(np.isfinite(lo + hi)):
        raise ConfigError(f"domain must be a half-width W > 0, a Box or (lo, hi) of shape ({n},) with lo < hi")
    return lo, hi


def resolve_exclusion(system, s: ExpressionSettings, exclude=None):
    """The verified set E excluded from the decrease check: `exclude` if given, else per `s.exclusion`."""
    if exclude is not None:
        return exclude
    if s.exclusion == "none":
        return None
    from certroa.certificates.sep_neighbourhood import sep_neighbourhood

    return sep_neighbourhood(system)


def confirmed_counterexample(system, cand: ExpressionCandidate, verdict: Verdict, c: float, exclude):
    """The first verifier counterexample re-checked by intervals (`V_hi <= c`, `g_lo >= 0`, outside E), or None."""
    X = np.asarray(verdict.counterexamples, float).reshape(-1, system.n)
    if X.shape[0] == 0:
        return None
    _, v_hi = cand.value_enclosure(X)
    g_lo, _ = cand.lie_enclosure(system, X)
    ok = (v_hi <= c) & (g_lo >= 0)
    if exclude is not None:
        ok &= ~exclude.contains(X)
    return X[np.flatnonzero(ok)[0]] if ok.any() else None


def sampled_bracket(system, cand, lo, hi, exclude, samples: int, seed: int) -> float:
    """A level above which the verifier must fail (module docstring); a search bound, never a claim."""
    if samples <= 0:
        return np.inf
    rng = np.random.default_rng(seed)
    X = rng.uniform(lo, hi, (samples, system.n))
    bad = cand.lie(system, X) >= 0
    if exclude is not None:
        bad &= ~exclude.contains(X)
    c_bad = float(cand.value(X[bad]).min()) if bad.any() else np.inf
    F = rng.uniform(lo, hi, (samples, system.n))
    axis, side = rng.integers(0, system.n, samples), rng.integers(0, 2, samples)
    F[np.arange(samples), axis] = np.where(side == 1, hi[axis], lo[axis])
    return min(c_bad, float(cand.value(F).min()))


def verify_expression(system, V, level: float | None = None, domain=None, settings: ExpressionSettings | None = None,
                      *, exclude=None, name: str | None = None, hint: float | None = None) -> VerifyResult:
    """Verify a user's V at `level`, or search its largest provable level (module docstring).

    Args:
        system: the `System`.
        V: SX expression of `system.x_sym`, a callable building one, a formula string over `x1..xn`, or an
            `ExpressionCandidate` (reused as is).
        level: the level c to prove; None for the largest-level search.
        domain: the box D (`resolve_domain`).
        settings: `ExpressionSettings` (budget, search tolerance, exclusion, seed).
        exclude: a verified QuadraticSublevel/Ball to exclude instead of `settings.exclusion`.
        name: region name (default `<case>_expression`).
        hint: a level to try first in the search (e.g. the level an SOS proposal claims); proven like any other.
    """
    t0, p0 = time.perf_counter(), time.process_time()
    s = settings or ExpressionSettings()
    cand = V if isinstance(V, ExpressionCandidate) else ExpressionCandidate(system, V, second_order=s.second_order)
    if cand.system is not system:
        raise ConfigError("the ExpressionCandidate was built for another system")
    lo, hi = resolve_domain(system, domain)
    E = resolve_exclusion(system, s, exclude)
    vs = s.verifier()
    history, calls = [], {}

    def check(c):
        v = verify_level(system, cand, c, exclude=E, domain=(lo, hi), settings=vs)
        cex = confirmed_counterexample(system, cand, v, c, E) if v.status == "refuted" else None
        status = "inconclusive" if v.status == "refuted" and cex is None else v.status
        history.append((float(c), status, round(v.time_s, 3)))
        calls[float(c)] = (status, v, cex)
        return status

    if level is not None:
        check(float(level))
        best = float(level) if calls[float(level)][0] == "verified" else None
        deciding = float(level)
    else:
        best, deciding = _search(system, cand, check, lo, hi, E, s, hint)
    status, verdict, _ = calls[deciding] if deciding is not None else ("inconclusive", None, None)
    refuted = sorted(c for c, (st, _, _) in calls.items() if st == "refuted" and (best is None or c > best))
    cex_level = refuted[0] if refuted else None
    cex = calls[cex_level][2] if cex_level is not None else None
    c_out = best if best is not None else (deciding if deciding is not None else float("nan"))
    reason = verdict.reason if verdict is not None else "no level above V(0) is below the sampled bracket"
    evidence = {"method": "expression (user V through the shared verifier)", "level": c_out, "formula": cand.formula,
                "domain_box": [lo.tolist(), hi.tolist()], "history": history, "settings": s.to_dict(),
                "exclusion": None if E is None else {"type": E.type_name, **E.evidence},
                "verdict": None if verdict is None else verdict.evidence(),
                "counterexample": None if cex is None else cex.tolist(), "counterexample_level": cex_level,
                "time_s": time.perf_counter() - t0, "cpu_s": time.process_time() - p0}
    lin = system.meta.get("linear_change")
    coords = None if lin is None else np.asarray(lin["T"], float)
    name = name or f"{system.name}_expression"
    region = ExpressionSublevel(cand.expr, system.x_sym, c_out, lo, hi, cand.formula, name=name,
                                status="inconclusive" if status == "verified" else status, evidence=evidence,
                                coords=coords)
    if status == "verified":
        rec = verifier_record(verdict, region, kind="expression", formula=cand.formula)
        region = ExpressionSublevel(cand.expr, system.x_sym, c_out, lo, hi, cand.formula, name=name, kind="verified",
                                    status="verified", evidence=evidence, coords=coords, proof=rec)
    return VerifyResult(status, c_out, cex, cex_level, reason, (lo, hi), region, verdict, history,
                        evidence["time_s"], evidence["cpu_s"])


def _search(system, cand, check, lo, hi, E, s: ExpressionSettings, hint=None):
    """Geometric bisection on `t = c - V(0)`; returns `(best proven level or None, deciding level or None)`."""
    v0 = float(cand.value(np.zeros((1, system.n)))[0])
    c_hi = sampled_bracket(system, cand, lo, hi, E, s.bracket_samples, s.seed)
    t_hi = c_hi - v0
    if not t_hi > 0:
        return None, None
    t = 0.5 * t_hi if np.isfinite(t_hi) else 1.0
    if hint is not None and 0 < hint - v0 < t_hi:
        t = float(hint) - v0
    t_init, t_lo, best, lowest = t, 0.0, None, None
    for _ in range(s.max_calls):
        c = v0 + t
        if check(c) == "verified":
            t_lo, best = t, c
        else:
            t_hi, lowest = t, c
        if np.isfinite(t_hi) and t_lo > 0 and t_hi / t_lo <= 1 + s.rel_tol:
            break
        t = 2 * t if not np.isfinite(t_hi) else (t / 4 if t_lo == 0 else np.sqrt(t_lo * t_hi))
        if t_lo == 0 and t < t_init * 1e-8:
            break
    return best, (best if best is not None else lowest)
