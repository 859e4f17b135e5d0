"""Entry point: train a neural V, verify it (CEGIS), and return the verified base ROA as a Region.

    region = certify_neural(system)                      # settings: system.settings.neural, then kwargs
    region = certify_neural(system, R=0.5, widths=(16, 16), steps=1500)

Steps.
1. Warm start: fit V to the quadratic `x^T P x` (P from `P=`, else the Lyapunov function of the linearisation).
2. Train on B_R (`train.Trainer`).  Then `c* = ` a guaranteed lower bound of `min_{||x|| = R} V`
   (`levels.level_on_sphere_lower_bound`).
3. Falsify by sampling (`falsify_samples` states of B_R); any state of `{V <= c*}` with `Vdot >= 0` goes
   back into training without a verifier call.  Otherwise ask the shared verifier (`verify_level`) for
   `Vdot < 0` on `{V <= c*}` inside the domain box `[-R, R]^n`,
   minus the verified set E (`resolve_exclusion`; default the verified quadratic certificate of the warm
   start P, so the thin shell around the SEP, where Vdot is tiny and cells must be tiny, is never tested).
   Refuted or inconclusive: feed the counterexample cells back (their centres and `CEX_PER_CELL` uniform
   states in each), train `steps // 2` more, repeat, up to `cegis_rounds` times.
4. If `c*` still does not verify, bisect `c` in `(c_E, c*)` (`levels` steps) for the largest verified level,
   `c_E` the sampled min of V on the boundary of E (then `c_E` itself is tried if nothing above verified).
5. The answer is a `NeuralSublevel` of kind `verified` only when a level verified under the production cell
   test (`Verdict.proven`), with the verdict's proof record (`certificates.records`; its child is the exclusion's
   record); otherwise a region of kind `reference`, status `refuted`/`inconclusive`, with the same evidence.

The verifier proves `V > c` on the faces of the domain box D, so `{V <= c} ∩ D` is sound whatever c.  D is
first a tight box around the sampled extent of `{V <= c}` (`LevelRays`, two margins) and `[-R, R]^n` only if
V > c cannot be proven on its faces: in 6-D most cells of `[-R, R]^n` lie far outside the set.  When the
level is at most the guaranteed `c*` (evidence `inside_ball`), the set also lies in B_R (paper eq. base).
The guaranteed c* (branch and bound on interval cells) is computed for
`n <= sphere_bound_max_n` only: in 4-D and 6-D it stays far too loose within any affordable cell budget
(measured: 6-D, 40k cells, 170 s, lower bound 1000x below the sampled minimum), so there the sampled sphere
minimum is the level tried and `c_star` is reported as 0 (not guaranteed).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from tqdm.auto import tqdm

from certroa.certificates.candidate import CellBounds
from certroa.certificates.levels import level_on_sphere_lower_bound
from certroa.certificates.neural import radius
from certroa.certificates.neural.candidate import NeuralCandidate
from certroa.certificates.neural.region import NeuralSublevel
from certroa.certificates.neural.train import Trainer, falsify, sphere_samples
from certroa.certificates.neural.zubov import ZubovTrainer, face_minimum, zubov_data
from certroa.certificates.quadratic import certify_quadratic
from certroa.certificates.records import verifier_record
from certroa.certificates.sep_neighbourhood import lyapunov_matrix, sep_neighbourhood
from certroa.certificates.verifier import verify_level
from certroa.errors import ConfigError, VerificationError
from certroa.regions import Ball, QuadraticSublevel
from certroa.settings import CertificateSettings, NeuralSettings, VerifierSettings
from certroa.threads import single_threaded

CEX_PER_CELL = 16
BOUNDS_TEXT = {"affine": "first-order Taylor models of V, grad V, f and Vdot (neural/affine.py)",
               "crown": "backward linear bound propagation of V and Vdot (neural/crown.py)",
               "affine+crown": "the tighter of first-order Taylor models and backward linear bound propagation "
                               "(neural/affine.py, neural/crown.py)"}


class _ValuesOnly:
    """The candidate seen by the sphere branch and bound, which reads only `v_lo`: skips the Hessian enclosure."""

    def __init__(self, cand: NeuralCandidate):
        self.n, self.value, self._cand = cand.n, cand.value, cand

    def cell_bounds(self, lo, hi) -> CellBounds:
        v_lo, v_hi = self._cand.value_bounds(lo, hi)
        nan = np.full(v_lo.shape, np.nan)  # never read by the sphere bound
        return CellBounds(v_lo, v_hi, nan, nan)


class _Clock:
    """Wall and process-CPU seconds per phase (CPU time stays honest on a shared machine)."""

    def __init__(self):
        self.wall, self.cpu, self._open = {"train": 0.0, "verify": 0.0}, {"train": 0.0, "verify": 0.0}, None

    def start(self, phase):
        self._open = (phase, time.perf_counter(), time.process_time())

    def stop(self):
        phase, w, c = self._open
        self.wall[phase] += time.perf_counter() - w
        self.cpu[phase] += time.process_time() - c

    def __call__(self, phase):
        clock = self

        class _Ctx:
            def __enter__(self):
                clock.start(phase)

            def __exit__(self, *exc):
                clock.stop()
        return _Ctx()


def _verify(system, cand, c, exclude, R, vs, progress=False, rays=None, margins=(1.2, 1.6), cell_test=None,
            executor=None):
    """Verify level c on a domain box D: first tight boxes around the sampled extent of `{V <= c}` (`rays`, a
    `LevelRays` of this candidate, enlarged by each of `margins`), then `[-R, R]^n`.  The verifier proves `V > c`
    on the faces of D (else the verdict says `domain_boundary` and the next box is tried), so each D is sound; a
    tight D only saves the cells that `[-R, R]^n` spends proving `V > c` far outside the set (in 6-D most of the
    box).  Returns `(verdict, (lo, hi))`."""
    full = (-R * np.ones(system.n), R * np.ones(system.n))
    boxes = [rays.box(c, m) for m in margins] if rays is not None else []
    boxes = [b for b in boxes if b is not None] + [full]
    for lo, hi in boxes:
        v = verify_level(system, cand, c, exclude=exclude, domain=(lo, hi), settings=vs, cell_test=cell_test,
                         executor=executor)
        if progress:  # one line per verifier call: a call can take a while in 4-D / 6-D
            tqdm.write(f"  {system.name} neural verifier: c = {c:.4g}, box half-width <= {float(hi.max()):.3g}: "
                       f"{v.status} ({v.n_cells} cells, {v.time_s:.1f} s)", file=sys.stderr)
        if not v.domain_boundary:
            return v, (lo, hi)
    return v, (lo, hi)


class LevelRays:
    """V sampled along `dirs` random rays from the SEP (plus the 2n axis rays), `steps` points each up to
    `R sqrt(n)` (points outside `[-R, R]^n` count as beyond every level): computed once per candidate, then
    `box(c, margin)` reads the extent of `{V <= c}` for any level c at no further network evaluation.

    The level search asks for boxes at many levels of one network (the bisection: 13 verifier calls, two margins
    each); sampling the rays afresh for each was 4.8 CPU s a box on a 32-32 network, ~90 % of a 2-D stage's
    verify phase.  A search aid only: `verify_level` proves V > c on the box's faces before anything is claimed.
    """

    def __init__(self, cand, R: float, rng, dirs: int = 4000, steps: int = 400):
        n = cand.n
        d = rng.standard_normal((dirs, n))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        self.d = np.vstack([d, np.eye(n), -np.eye(n)])
        self.t = np.linspace(0.0, R * np.sqrt(n), steps + 1)[1:]
        X = (self.d[:, None, :] * self.t[None, :, None]).reshape(-1, n)
        inside = np.all(np.abs(X) <= R, axis=1)
        v = np.full(X.shape[0], np.inf)
        v[inside] = cand.value(X[inside])
        self.v, self.R, self.steps = v.reshape(self.d.shape[0], steps), float(R), steps

    def box(self, c: float, margin: float):
        """A box `[-b, b]` around the sampled extent of the component of `{V <= c}` at the SEP, times `margin`,
        capped at R (None if it would be the whole `[-R, R]^n`)."""
        out = self.v > c
        first = np.where(out.any(1), out.argmax(1), self.steps - 1)  # first sample beyond the level on each ray
        ext = np.max(np.abs(self.d * self.t[first][:, None]), axis=0) * margin
        b = np.minimum(ext, self.R)
        if np.all(b >= self.R):
            return None
        return -b, b


def resolve_exclusion(system, exclude, P: np.ndarray, s: NeuralSettings, executor=None):
    """The verified set E the verifier excludes, and a JSON-able description of it.

    `exclude` may be a verified `QuadraticSublevel` / `Ball` (used as given; the verifier checks its kind),
    "quadratic" (the largest verified sublevel set of `x^T P x`, `certify_quadratic` with the SEP
    neighbourhood excluded), "sep" (`sep_neighbourhood`), or None (the setting `exclusion`).  "quadratic"
    falls back to "sep" when no level of the quadratic verifies within `quadratic_max_cells` per call.
    """
    choice = s.exclusion if exclude is None else exclude
    if isinstance(choice, (QuadraticSublevel, Ball)):
        return choice, _describe(choice, "given")
    if choice == "quadratic":
        try:
            q = certify_quadratic(system, P, method="neural exclusion (quadratic warm start)",
                                  settings=CertificateSettings(max_cells=s.quadratic_max_cells,
                                                               rel_tol=s.quadratic_rel_tol),
                                  executor=executor)
            return q, _describe(q, "quadratic")
        except VerificationError:
            choice = "sep"
    if choice == "sep":
        E = sep_neighbourhood(system)
        return E, _describe(E, "sep")
    raise ConfigError(f"exclude must be a verified QuadraticSublevel/Ball, 'quadratic', 'sep' or None, got {choice!r}")


def _describe(E, how: str) -> dict:
    d = {"how": how, "type": E.type_name, "status": E.status}
    if isinstance(E, QuadraticSublevel):
        d.update(P=np.asarray(E.P).tolist(), c=float(E.c))
    else:
        d.update(center=np.asarray(E.center).tolist(), radius=float(E.radius))
    return d


def _level_inside(cand, E, rng, m: int = 20000) -> float:
    """Sampled `min V` on the boundary of E (a starting guess for the level bisection, not a proof)."""
    d = rng.standard_normal((m, cand.n))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    if isinstance(E, QuadraticSublevel):
        X = np.linalg.solve(np.linalg.cholesky(E.P).T, d.T).T * np.sqrt(E.c)
    else:
        X = np.asarray(E.center) + E.radius * d
    return 0.999 * float(cand.value(X).min())


def _cex_states(verdict, rng, per_cell: int) -> np.ndarray:
    lo, hi = np.asarray(verdict.counterexample_lo), np.asarray(verdict.counterexample_hi)
    pts = [np.asarray(verdict.counterexamples).reshape(-1, lo.shape[1] if lo.size else 0)] if lo.size else []
    for a, b in zip(lo, hi, strict=True):
        pts.append(rng.uniform(a, b, (per_cell, a.size)))
    return np.vstack(pts) if pts else np.zeros((0, 0))


def certify_neural(system, **kwargs):
    """Train, verify and return the neural base ROA (see module docstring and `_certify` for the arguments).

    torch and numpy's BLAS are held to one thread meanwhile, and the caller's thread counts restored after
    (`certroa.threads.single_threaded`): the batches are many small matrix products, for which extra threads
    only contend (5x slower measured on the shared 2-core machine).
    """
    with single_threaded(blas=True):
        return _certify(system, **kwargs)


def _certify(system, *, settings: NeuralSettings | None = None, P=None, exclude=None,
             verifier: VerifierSettings | None = None, cell_test=None, progress: bool = True, curve_path=None,
             executor=None, oracle=None, **overrides):
    """Train, verify and return the neural base ROA, growing R while the proven level is limited by it.

    Args:
        system: the `System`.
        settings: `NeuralSettings` (default: the system's `[neural]` settings, `system.settings.neural`).
        P: `(n, n)` quadratic warm start (e.g. the optimised quadratic certificate's P); None: Lyapunov of A.
        exclude: the verified set E the verifier excludes (`resolve_exclusion`): a verified
            `QuadraticSublevel`/`Ball`, "quadratic" (largest verified level set of `x^T P x`), "sep" (the SEP
            neighbourhood), or None (the setting `exclusion`, default "quadratic").
        verifier: `VerifierSettings` of every verifier call (None: defaults with the cell budget
            `verify_max_cells` per call).
        cell_test: the verifier's cell-test strategy (default: the production one; a region of kind verified
            needs it).
        progress: tqdm bars while training.
        curve_path: where to save the training curve (`.npz`), or None.
        executor: where the verifier's cells are classified (`certroa.executors`; None: this process); the
            verdicts are the serial ones.
        oracle: the oracle of the zubov training's targets (None: `SimulationOracle(system)`).
        **overrides: any `NeuralSettings` field (then the fields left None / "auto" are resolved by the state
            dimension, `NeuralSettings.resolve`).

    Returns:
        `S ∪ E` (`radius.compose`, setting `union`), or the `NeuralSublevel` S alone.
    """
    s = (settings or NeuralSettings.from_system(system)).override(**overrides).resolve(system)
    if P is None:
        P = lyapunov_matrix(system.A, np.eye(system.n))
    t_ex = time.perf_counter()
    exclude, exclusion_info = resolve_exclusion(system, exclude, P, s, executor=executor)
    t_ex = time.perf_counter() - t_ex
    # roundoff 1e-9 (not 1e-12): float64 gradients of a network can lose more digits than a quadratic form
    vs = verifier or VerifierSettings(max_cells=s.verify_max_cells, roundoff=1e-9)
    rng = np.random.default_rng(s.seed + 1)
    R_max = radius.largest(system, s)
    if s.R is None and (s.training == "zubov" or s.R_window):  # the first radius reads the oracle (radius.initial)
        oracle = oracle or _oracle(system)
    R = min(s.R if s.R is not None else radius.initial(system, exclude, s, oracle), R_max)
    clock, trainer, tried, best = _Clock(), None, [], None
    for k in range(s.R_rounds + 1):
        # a growth round tests whether a bigger box pays: trained on from the previous network, with at most
        # `R_cegis_rounds` CEGIS rounds and `R_levels` bisection steps (Case I: 4 falsified rounds of 750 steps
        # each, then 12 bisection steps, bought a smaller set)
        sk = s.override(R=R) if k == 0 else s.override(R=R, cegis_rounds=min(s.cegis_rounds, s.R_cegis_rounds),
                                                        levels=min(s.levels, s.R_levels))
        with clock("train"):
            trainer = _trainer(system, sk, P, trainer, exclude, oracle, rng, progress)
            # a growth round trains on from the previous network (half the steps, as a CEGIS round does)
            trainer.train(None if k == 0 else max(1, s.steps // 2), desc=f"{system.name} neural V (R = {R:.3g})")
        region = _attempt(system, sk, trainer, exclude, exclusion_info, vs, rng, cell_test, progress, clock,
                          executor=executor)
        region.evidence["exclusion_time_s"] = t_ex
        best, gain = radius.better(best, region, exclude, rng)
        row = {**radius.summary(region), "gain": gain if k > 0 else None}
        tried.append(row)
        why = radius.stop(region, gain, k, R, R_max, s)
        R_next = min(R * s.R_growth, R_max)
        if why is None:  # box-limited: grow only where the true ROA goes on beyond the box (radius.box_limits)
            with clock("verify"):
                oracle = oracle or _oracle(system)
                cand = NeuralCandidate(trainer.net.arrays(), bounds=s.bounds)
                row["box_limits"] = radius.box_limits(system, cand, region.evidence["level"], R, oracle, rng,
                                                      faces=s.training == "zubov")
            if not row["box_limits"]["limited"]:
                why = "no stable state beyond the box where the set meets it"
        if why is not None:
            row["stop"] = why
            break
        R = R_next
    if curve_path is not None:
        trainer.log.save(curve_path)
    best.evidence["radius_rounds"] = tried
    for phase in ("train", "verify"):  # every round's time, not only the kept one's
        best.evidence[f"{phase}_time_s"], best.evidence[f"{phase}_cpu_s"] = clock.wall[phase], clock.cpu[phase]
    return radius.compose(system, best, exclude, exclusion_info, s)


def _oracle(system):
    from certroa.oracle import SimulationOracle  # the oracle labels training data and search aids only

    return SimulationOracle(system)


def _trainer(system, s, P, previous, exclude, oracle, rng, progress):
    """The trainer of radius `s.R`: a new one (warm start P) in the first round, else the previous one trained on
    (its settings' R replaced; the zubov targets redrawn on the new box)."""
    if previous is None:
        if s.training == "lyapunov":
            return Trainer(system, s, P, progress=progress)
        t = ZubovTrainer(system, s, P, progress=progress)
    else:
        t = previous
        t.s = s
        if s.training == "lyapunov":
            return t
    oracle = oracle or _oracle(system)
    stop = exclude if isinstance(exclude, QuadraticSublevel) else None
    t.set_data(zubov_data(system, s, s.R, rng, oracle, stop=stop))
    return t


def _attempt(system, s, trainer, exclude, exclusion_info, vs, rng, cell_test, progress, clock, executor=None):
    """CEGIS rounds and the level bisection at the radius `s.R` with the trained `trainer`; a `NeuralSublevel`."""
    history = []
    verdict, history = None, []
    box = (-s.R * np.ones(system.n), s.R * np.ones(system.n))
    for rnd in range(s.cegis_rounds + 1):
        cand = NeuralCandidate(trainer.net.arrays(), bounds=s.bounds)
        clock.start("verify")
        rays = None  # sampled once per network, when its first verifier call needs a box (LevelRays)
        c_lb = 0.0
        if s.training == "zubov":  # below the unstable training states, capped by the box's faces
            c_ub = face_minimum(cand, s.R, rng)
            c_try = trainer.first_level(cand)
        else:
            c_ub = float(cand.value(sphere_samples(rng, 100 * s.sphere_samples, system.n, s.R)).min())
            if system.n <= s.sphere_bound_max_n:
                c_lb, c_ub = level_on_sphere_lower_bound(_ValuesOnly(cand), s.R, rel_tol=0.01,
                                                         max_cells=s.sphere_cells)
            # the level tried: the guaranteed c* when the bound is tight, else the sphere value found (still sound:
            # the verifier proves V > c on the faces of [-R, R]^n; only the "inside B_R" reading is then lost)
            c_try = c_lb if c_lb >= 0.95 * c_ub else c_ub
        last = rnd == s.cegis_rounds
        X = falsify(cand.net, system, c_try, s.R, rng, s.falsify_samples, box=s.training == "zubov")
        if X.shape[0] and not last:  # cheap sampled counterexamples first: no verifier call needed
            history.append({"round": rnd, "c_star": c_lb, "c_try": c_try, "status": "falsified",
                            "states": int(X.shape[0])})
            clock.stop()
        else:
            rays = LevelRays(cand, s.R, rng)
            verdict, box = _verify(system, cand, c_try, exclude, s.R, vs, progress, rays, cell_test=cell_test,
                                   executor=executor)
            clock.stop()
            history.append({"round": rnd, "c_star": c_lb, "c_star_upper": c_ub, "c_try": c_try,
                            "status": verdict.status,
                            "reason": verdict.reason, "cells": verdict.n_cells, "time_s": verdict.time_s,
                            "box": float(box[1].max())})
            if verdict.verified or last:
                break
            X = _cex_states(verdict, rng, CEX_PER_CELL)
            if X.size == 0:  # nothing to learn from (e.g. the budget ran out before any failing cell)
                break
        trainer.add_counterexamples(X)
        with clock("train"):
            trainer.train(max(1, s.steps // 2), desc=f"{system.name} CEGIS {rnd + 1}")

    best_c, best = (c_try, verdict) if verdict.verified else (0.0, None)
    if best is None:  # bisection for the largest verified level below c*
        clock.start("verify")
        # below the V-level of E's boundary, {V <= c} \\ E is (nearly) empty: start the bisection there
        lo_c, hi_c = min(_level_inside(cand, exclude, rng), 0.5 * c_try), c_try
        for _ in range(s.levels):
            mid = 0.5 * (lo_c + hi_c)
            v, vbox = _verify(system, cand, mid, exclude, s.R, vs, progress, rays, cell_test=cell_test,
                              executor=executor)
            history.append({"round": "bisection", "c": mid, "status": v.status, "reason": v.reason,
                            "cells": v.n_cells, "time_s": v.time_s, "box": float(vbox[1].max())})
            if v.verified:
                lo_c, best_c, best, box = mid, mid, v, vbox
            else:
                hi_c = mid
        if best is None and lo_c > 0:  # the start itself (a guess from samples: verified like any level)
            v, vbox = _verify(system, cand, lo_c, exclude, s.R, vs, progress, rays, cell_test=cell_test,
                              executor=executor)
            history.append({"round": "bisection start", "c": lo_c, "status": v.status, "reason": v.reason,
                            "cells": v.n_cells, "time_s": v.time_s, "box": float(vbox[1].max())})
            best_c, best = (lo_c, v) if v.verified else (0.0, None)
            if v.verified:
                box = vbox
        clock.stop()

    net = trainer.net.arrays()
    final = best if best is not None else verdict
    evidence = {"method": f"neural Lyapunov ({s.training} training), {BOUNDS_TEXT[s.bounds]} + shared verifier",
                "level": best_c, "c_star": c_lb, "c_star_upper": c_ub, "inside_ball": bool(best_c <= c_lb),
                "c_limit": c_ub, "R": s.R, "widths": list(s.widths), "training": s.training,
                "bounds_setting": s.bounds,
                "cells": final.n_cells, "cells_proven": final.n_proven, "cells_proven_direct": final.n_proven_direct,
                "depth": final.depth_reached, "bounds": f"{BOUNDS_TEXT[s.bounds]} per cell, per-cell multipliers "
                "for the level and the exclusion, tight domain box proven by the verifier's face check",
                "exclude": exclusion_info,
                "history": history, "settings": s.to_dict(), "verdict": final.evidence()}
    lo, hi = box if best is not None else (-s.R * np.ones(system.n), s.R * np.ones(system.n))
    evidence["domain_box"] = [np.asarray(lo).tolist(), np.asarray(hi).tolist()]
    if best is not None and best.proven:
        rec = verifier_record(best, NeuralSublevel(net, best_c, lo, hi))
        return NeuralSublevel(net, best_c, lo, hi, name=f"{system.name}_neural", kind="verified", status="verified",
                              evidence=evidence, proof=rec)
    if best is not None:  # verified only by a test's cell-test strategy: its claim, proving nothing
        return NeuralSublevel(net, best_c, lo, hi, name=f"{system.name}_neural", kind="reference",
                              status="inconclusive", evidence={**evidence, "strategy": best.strategy})
    return NeuralSublevel(net, c_lb, lo, hi, name=f"{system.name}_neural", kind="reference",
                          status=verdict.status, evidence=evidence)
