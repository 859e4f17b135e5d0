"""The verification radius R of the neural certificate, and the certificate that is never worse than its warm start.

* `initial`: R from the warm-start set E (the verified quadratic the training starts from and the verifier
  excludes), `R = R_scale * e` with e the largest half-width of E's bounding box, so `[-R, R]^n` always holds E;
  at least `R_window * w` (w the evaluation window, `R_window` by dimension) where the oracle finds the true ROA
  meeting the window's faces (`meets_faces`); zubov training: at least w.
  (A fixed radius caps a certificate: Case I's paper preset R = 0.5 proved 16 % of the window where R = 1.0
  proves 55 %, and on a user's SMIB loading R = 0.5 gave 24 % against the quadratic's 65 %.)
* `limited`: the proven level is limited by the box, not by the decrease condition: it reaches 0.9 of
  `c_limit`, the sampled `min V` on the sphere `||x|| = R` (lyapunov training) or on the faces of `[-R, R]^n`
  (zubov training).  `certify_neural` then grows R by `R_growth` and trains on, up to `R_rounds` times and
  `largest` (`R_max`, default `2 sqrt(n)` times the evaluation window).
* `box_limits`: which constraint limits a box-limited level: the box only where the true ROA goes on beyond
  it.  The states where the set meets the box (sampled on the sphere / faces with `V <= (1 + TOUCH) c`) are pushed
  out along their rays by `PUSH` (10 % beyond the box, not to the next radius: Case I's ROA ends 0.29 beyond the
  window's face x1 = 1, inside a grown box of 1.5) and labelled by the oracle; if none is stable, a bigger box
  cannot carry the set further there, and R does not grow (no training, no verifier call spent on it).
* `better`: of two verified attempts the larger set (Monte Carlo in the hull of their boxes, union with E), and
  the relative gain of the later one; `stop` ends the growth at the first round whose gain is below
  `R_min_gain` (measured on the idle machine before this rule: Case I grew R = 1 -> 1.5 -> 2.25 -> 2.83 for
  220 s and kept nothing beyond R = 1).
* `compose`: `S ∪ E` as one `Union` of kind verified (`Union.of_verified`): S proven by the verifier with E
  excluded, E proven by its own verifier call; each member passes `certroa.regions.trust` and the union's proof
  record has their records as children, so every state of the union lies in the ROA.  With no neural level
  proven, the union holds E alone: the certificate is never smaller than the set it started from.
"""

from __future__ import annotations

import numpy as np

from certroa.regions import QuadraticSublevel, Union
from certroa.regions.trust import check

#: fraction of the box-limited level above which a proven level counts as limited by the box
LIMITED = 0.9
#: states of the box's boundary with `V <= (1 + TOUCH) * level` count as where the set meets the box
TOUCH = 0.05
#: at most this many of those states are pushed out and labelled by the oracle (`box_limits`)
TOUCH_STATES = 64
#: how far beyond the box (a factor along each ray) the touching states are labelled
PUSH = 1.1
#: states of the window's faces labelled by the oracle to choose the first radius of the zubov training
FACE_STATES = 512


def largest(system, s) -> float:
    """`R_max`: the setting, else `2 sqrt(n)` times the evaluation window (twice the ball through the window's
    corners: a ROA reaching beyond the window needs a box beyond it, on whose faces V > c can be proven)."""
    return float(s.R_max) if s.R_max is not None else float(2.0 * np.sqrt(system.n) * system.evaluation.window)


def half_widths(E) -> np.ndarray:
    """`(n,)` half-widths of E's bounding box (ellipsoid `x^T P x <= c`: `sqrt(c (P^-1)_ii)`; ball: its radius)."""
    if isinstance(E, QuadraticSublevel):
        return np.sqrt(float(E.c) * np.diag(np.linalg.inv(np.asarray(E.P, float))))
    lo, hi = E.bounding_box()
    return 0.5 * (np.asarray(hi) - np.asarray(lo))


def initial(system, E, s, oracle=None, rng: np.random.Generator | None = None) -> float:
    """First radius: `R_scale` times the largest half-width of the warm-start set E, and at least `R_window`
    times the evaluation window w where the true ROA meets the window's faces (`meets_faces`, with `oracle`;
    without one it is assumed to); zubov training: at least w in any case.  The zubov targets come from the
    oracle anywhere, and where the true ROA meets the faces a level set of V can only follow it inside a box
    beyond them (Case I: the exact Zubov cost allows 0.71 of the true ROA in `[-w, w]^2` and 0.93 in
    `[-1.5 w, 1.5 w]^2`); where it does not (a ROA inside the window, e.g. a limit cycle's), the window's own
    box holds it and a bigger one only thins the data.  The lyapunov training's set lies in the ball B_R: a
    ball of 1.25 windows (n = 3-5) lets it reach the faces (Case II: 0.61 / 0.53 of the true ROA at R = 1.25 w,
    seeds 0 / 1; 0.42 at R = 0.8 with a smaller network; `R_window` resolved by dimension)."""
    s = s if s.resolved else s.resolve(system)
    R = float(s.R_scale * np.max(half_widths(E)))
    zubov = s.training == "zubov"
    if not s.R_window and not zubov:
        return R
    w = float(system.evaluation.window)
    beyond = True if oracle is None else meets_faces(system, oracle, rng or np.random.default_rng(s.seed))
    R = max(R, s.R_window * w) if beyond else R
    return max(R, w) if zubov else R


def meets_faces(system, oracle, rng: np.random.Generator, m: int = FACE_STATES) -> bool:
    """Does the true ROA meet the faces of the window box `[-w, w]^n`?  `m` states uniform on the faces, labelled
    by the oracle; True when any is stable.  A search choice only (how big a box to train and verify in)."""
    X = boundary_states(system.n, float(system.evaluation.window), rng, m, faces=True)
    return bool(np.any(np.asarray(oracle.label(X).labels) == 1))


def limited(region) -> bool:
    """The proven level of a neural attempt is limited by the box (module docstring)."""
    ev = region.evidence
    return bool(ev.get("level", 0.0) >= LIMITED * float(ev.get("c_limit", np.inf)))


def summary(region) -> dict:
    """One JSON-able line per radius round."""
    ev = region.evidence
    return {"R": ev["R"], "status": region.status, "level": ev["level"], "c_limit": ev.get("c_limit"),
            "limited_by_box": limited(region) if region.kind == "verified" else False, "cells": ev.get("cells")}


def better(best, region, E, rng: np.random.Generator, samples: int = 40_000):
    """`(kept, gain)`: the larger of two attempts (a verified one beats any other; Monte Carlo of `S ∪ E` in the
    hull of both boxes, the later attempt on a tie) and the relative gain `(|new| - |best|) / |best|` of the later
    one (0 when it is not verified, inf when nothing was verified before).  A search choice only: whichever is kept
    is proven."""
    if best is None or (region.kind == "verified" and best.kind != "verified"):
        return region, (np.inf if region.kind == "verified" else 0.0)
    if region.kind != "verified":
        return best, 0.0
    lo = np.minimum(best.lo, region.lo)
    hi = np.maximum(best.hi, region.hi)
    X = rng.uniform(lo, hi, (samples, lo.size))
    inE = E.contains(X)
    a, b = np.sum(best.contains(X) | inE), np.sum(region.contains(X) | inE)
    gain = float((b - a) / max(a, 1))
    return (region if b >= a else best), gain


def boundary_states(n: int, R: float, rng: np.random.Generator, m: int, faces: bool) -> np.ndarray:
    """`(m, n)` states on the sphere `||x|| = R` (faces False) or on the faces of `[-R, R]^n`."""
    if not faces:
        d = rng.standard_normal((m, n))
        return R * d / np.linalg.norm(d, axis=1, keepdims=True)
    F = rng.uniform(-R, R, (m, n))
    F[np.arange(m), rng.integers(0, n, m)] = np.where(rng.integers(0, 2, m) == 1, R, -R)
    return F


def box_limits(system, cand, level: float, R: float, oracle, rng: np.random.Generator, faces: bool,
               m: int = 20_000, push: float = PUSH) -> dict:
    """Is the box the limiting constraint of the proven `level`?  (module docstring, `box_limits`.)

    Returns `{"touching": k, "stable_beyond": j, "limited": j > 0}`: k states of the box's boundary where the set
    meets it (`V <= (1 + TOUCH) level`, the `TOUCH_STATES` lowest), j of them stable (oracle) when pushed out along
    their rays by `push`.  A search choice only (whether to spend a round on a bigger box); nothing proven.
    """
    X = boundary_states(system.n, R, rng, m, faces)
    v = cand.value(X)
    near = np.argsort(v)[:TOUCH_STATES]
    near = near[v[near] <= (1.0 + TOUCH) * level] if np.any(v[near] <= (1.0 + TOUCH) * level) else near[:8]
    out = X[near] * push
    labels = np.asarray(oracle.label(out).labels)
    j = int(np.sum(labels == 1))
    return {"touching": int(near.size), "stable_beyond": j, "limited": j > 0}


def stop(region, gain: float, round_: int, R: float, R_max: float, s) -> str | None:
    """Why the radius growth ends after this round (None: grow on).  In order: the attempt is not verified; a
    growth round gained less than `R_min_gain` of the set it was to enlarge; the proven level is limited by the
    decrease condition, not the box (`limited`); R is at `R_max`; the rounds are spent."""
    if region.kind != "verified":
        return "not verified"
    if round_ > 0 and gain < s.R_min_gain:
        return f"gain {gain:.3g} < R_min_gain {s.R_min_gain:g}"
    if not limited(region):
        return "level limited by the decrease condition"
    if R >= R_max:
        return "R_max reached"
    if round_ >= s.R_rounds:
        return "R_rounds spent"
    return None


def _proven(region, system) -> bool:
    """Trusted as a proven subset of the ROA: its proof record holds for `system` (`certroa.regions.trust`)."""
    return bool(check(region, system).ok)


def compose(system, S, E, exclusion_info: dict, s):
    """The returned certificate: `S ∪ E` (setting `union`, E a proven quadratic warm-start set), else S."""
    if not s.union or not isinstance(E, QuadraticSublevel) or not _proven(E, system):
        return S
    members = [S, E] if _proven(S, system) else [E]
    ev = S.evidence
    evidence = {"method": "neural sublevel set ∪ its verified warm-start set (both proven by the shared verifier)",
                "members": ["neural" if m is S else "warm start" for m in members],
                "neural_status": S.status, "neural_kind": S.kind,
                "level": ev.get("level"), "R": ev.get("R"), "c_star": ev.get("c_star"), "cells": ev.get("cells"),
                "training": ev.get("training"), "exclude": exclusion_info,
                "radius_rounds": ev.get("radius_rounds"),
                **{k: ev[k] for k in ("train_time_s", "verify_time_s", "train_cpu_s", "verify_cpu_s",
                                      "exclusion_time_s") if k in ev}}
    if len(members) == 1:  # the neural attempt itself, kept for the record (its region is not a member)
        evidence["neural_attempt"] = {k: ev[k] for k in ("history", "level", "R", "verdict") if k in ev}
    return Union.of_verified(members, system, name=f"{system.name}_neural", evidence=evidence)
