"""Settings of the neural certificate (training, verification ball, CEGIS), with the paper presets.

A case file may set any field in its `[neural]` table (`System.settings.neural`); explicit keyword arguments
to `certify_neural` or `NeuralSettings.from_system` win over the case file.  Fields left None (and `training =
"auto"`) are resolved per system by `NeuralSettings.resolve` from the state dimension n (`DEFAULTS_BY_DIMENSION`),
never from the case's name; `certify_neural` resolves before it trains.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar, Literal

from certroa.settings.base import Settings, ranged
from certroa.settings.certificate import MAX_CELLS

#: per state dimension n (the largest key <= n applies): how V is trained and its budget, for the fields left
#: None / "auto".  n <= 2: Zubov training (trajectory values, `zubov.py`) of a 32-32 network, in a box `R_window`
#: = 1.5 times the window where the true ROA meets the window's faces (`radius.initial`), no radius growth, no
#: CEGIS round: the first level (or the bisection below it) is proven on the network of the first training.  On
#: Case I it verifies 0.91-0.93 of the true ROA at seeds 0-3 (session 9; with two CEGIS rounds, session 8: 0.91,
#: 0.66, 0.87: a CEGIS round retrained a network whose bisection would have verified 0.93 and lowered V on the
#: faces) in 80-170 CPU s (a level set of the Zubov function can follow a ROA that meets the window's faces only
#: in a box beyond them; the exact Zubov cost allows 0.71 of the true ROA in the window's own box and 0.93 at 1.5
#: times it, `benchmarks/neural_zubov_ceiling.py`); a 24-24 or 16-16 network fits W too coarsely there.
#: 3 <= n <= 5: the lyapunov training of a 16-16 network in a ball of `R_window` = 1.25 windows where the true ROA
#: meets the window's faces, two CEGIS rounds, no growth (Case II: 0.61 / 0.53 of the true ROA at seeds 0 / 1; 0.42
#: at R = 0.8 with an 8-8 network and no CEGIS round; at 1.5 windows the first level is inconclusive; a
#: Zubov-trained 16-16 verifies 16 % of the slices alone, below its warm start).  n >= 6: the lyapunov training
#: in a ball of `R_scale` times the warm-start set only (`R_window = 0`: a window-sized ball does not close in
#: 6-D), with radius growth (benchmarks/results/neural_issue17.md, sessions 8 and 9).
DEFAULTS_BY_DIMENSION = {
    1: {"training": "zubov", "widths": (32, 32), "steps": 2000, "cegis_rounds": 0, "R_rounds": 0, "R_window": 1.5},
    3: {"training": "lyapunov", "widths": (16, 16), "steps": 1500, "cegis_rounds": 2, "R_rounds": 0,
        "R_window": 1.25},
    6: {"training": "lyapunov", "widths": (16, 16), "steps": 1500, "cegis_rounds": 6, "R_rounds": 3,
        "R_window": 0.0},
}
#: the fields `resolve` fills in from `DEFAULTS_BY_DIMENSION`
BY_DIMENSION = ("training", "widths", "steps", "cegis_rounds", "R_rounds", "R_window")


@dataclass(frozen=True)
class NeuralSettings(Settings):
    """Every number that changes the neural certificate.

    Attributes:
        widths: neurons per hidden layer of phi (paper Case I: 16 per layer, two hidden layers; None: by
            dimension, `DEFAULTS_BY_DIMENSION`).
        out: output dimension of phi (None: `max(n, widths[-1])`).
        eps: weight of `eps ||x||^2` in V (positive definiteness, bounded sublevel sets).
        R: radius of the verification ball B_R (training states, the sphere level c*, the domain box
            `[-R, R]^n`); None (default): chosen from the warm-start set E, `R = R_scale * e`, e the largest
            half-width of E's bounding box (zubov training: at least `R_window` times the evaluation window), so
            the box always holds the set the certificate starts from (a fixed radius can cap a certificate below
            its quadratic: the paper's Case I preset 0.5 did).  A number: that first radius.  Either way R then
            grows (`R_growth`, up to `R_rounds` times) while the proven level is limited by it.
        R_scale: first radius over the warm-start set's largest half-width (R = None).
        R_window: R = None: the first radius is at least this many evaluation windows where the oracle finds the
            true ROA meeting the window's faces (it can meet them, and a level set of V can only reach them inside
            a bigger box); 0: no window rule (R from the warm-start set only).  None: by dimension (n <= 2:
            1.5, zubov training, which also takes at least one window where the faces are not met; 3-5: 1.25;
            n >= 6: 0).
        R_growth: factor by which R grows while the proven level is limited by the box: when the level that
            verified is the sphere level `min_{||x|| = R} V` itself (the lyapunov training's set fills B_R), or
            reaches 0.9 of the sampled `min V` on the faces of `[-R, R]^n` (zubov training).
        R_rounds: growth rounds at most (None: by dimension; each trains on, from the previous network,
            `steps // 2` steps, and verifies again).  A round is only started where the box is the limiting
            constraint: the level is box-limited and the oracle finds the true ROA going on beyond the states where
            the set meets the box (`radius.box_limits`).
        R_cegis_rounds: CEGIS rounds of a growth round (at most `cegis_rounds`): the round only has to show
            whether the bigger box pays (Case I, before: 4 falsified rounds of 750 steps at R = 1.5 for a set
            7 % smaller than at R = 1).
        R_levels: bisection steps of a growth round (at most `levels`), for the same reason.
        R_min_gain: the growth stops at the first round whose verified set (`S ∪ E`, Monte Carlo) is less than
            this fraction larger than the best before it.
        R_max: largest radius (None: `2 sqrt(n)` times the evaluation window: a ROA reaching beyond the window
            needs a box beyond it, on whose faces V > c can be proven).
        union: return `S ∪ E`, the neural set S and the verified warm-start set E it excludes (both proven, so
            the union lies in the ROA; a `Union` of kind verified with both members' evidence), so the
            certificate is never smaller than its warm start; with no neural level proven, E alone.  False: the
            neural set S alone (a `NeuralSublevel`).
        training: how V is trained: "auto" (default: by dimension, `DEFAULTS_BY_DIMENSION`: "zubov" for n <= 2,
            else "lyapunov"), "lyapunov" (the loss of `train.py`: decrease margin on B_R and a fill term
            towards the sphere level) or "zubov" (`zubov.py`: values `W = 1 - exp(-V)` fitted to the Zubov
            function of simulated trajectories, `W(x0) = 1 - exp(-mu int ||x||^2 dt)` for stable states and 1 for
            unstable ones, plus the Zubov PDE residual `grad W . f + mu ||x||^2 (1 - W)` on collocation points;
            Liu et al., Automatica 2025).  Both are then verified the same way (CEGIS rounds, bisection).
        zubov_mu: mu of the Zubov function (scales V = mu int ||x||^2 dt).
        zubov_trajectories: initial states simulated for the Zubov targets (uniform in `[-R, R]^n`, labelled by
            the oracle; redrawn when R grows).
        zubov_collocation: collocation states of the PDE residual per resample (uniform in `[-R, R]^n`).
        zubov_pde_weight: weight of the PDE residual against the trajectory-value fit (Case I, R = 1, 1500 steps:
            0.1 fits W with RMS error 0.079 and its sampled decrease-safe set covers 71 % of the window; 1.0:
            0.12 and 69 %).
        zubov_residual: "relative" (default: the PDE residual divided by `mu ||x||^2`, scale-free near the SEP,
            `zubov.py`) or "absolute" (the published form).
        zubov_dt: step of the fixed-step RK4 that integrates `int ||x||^2 dt` along each trajectory (None: 0.1 /
            the largest |eigenvalue| of A, at most 0.05 s); the targets are training data only, never a proof.
        zubov_level_quantile: the first level tried is this quantile of V over the oracle-unstable training
            states (below it almost no unstable state lies in `{V <= c}`), capped by the sampled minimum of V on
            the faces of `[-R, R]^n`; the verifier then proves it or the bisection goes below.
        bounds: the neural cell bounds of the verifier: "crown" (default: backward linear bound propagation,
            `crown.py`; on the verifier's cells of Cases I-III tighter than the Taylor models on 99-100 % of them,
            median overestimate 2.4-4.9x smaller, at the same CPU per cell: Case III's stored certificate verifies
            in 221k cells against 357k, `benchmarks/results/neural_issue17.md`), "affine" (first-order Taylor
            models, `affine.py`) or "affine+crown" (both per cell, the tighter kept: both are sound).
        seed: seed of the initial weights and of every sample drawn in training.
        samples: training states drawn uniformly in B_R (redrawn every `resample` steps).
        sphere_samples: states drawn on the sphere ||x|| = R for the soft minimum of V there.
        resample: steps between redraws of the training states.
        warm_steps: Adam steps fitting V to the quadratic warm start `x^T P x` before the Lyapunov loss.
        steps: Adam steps of the training loss in round 0 (a CEGIS round trains `steps // 2`; None: by
            dimension).
        lr: Adam learning rate.
        rate: decay margin of the training loss, `Vdot <= -rate * V` (the linearisation of every paper case
            decays at 0.05 1/s, so V of any quadratic decays no faster than 0.1 V; keep `rate` below that).
        fill: weight of the term that pushes the sublevel set `{V <= min_{||x||=R} V}` to fill the ball.
        temperature: softness of the inside indicator and of the fill log-excess (relative to the level).
        collar: the decrease is trained on `{V <= (1 + collar) c_R}`, a collar beyond the claimed level.
        cegis_rounds: verifier calls with counterexamples fed back before giving up (None: by dimension).
        falsify_samples: uniform states of B_R searched for sampled counterexamples before each verifier call.
        cex_weight: loss weight of counterexample states relative to the uniform samples.
        levels: bisection steps of the largest verified level (used when c* itself does not verify).
        sphere_cells: cell budget of the branch and bound for the guaranteed `min_{||x|| = R} V`.
        sphere_bound_max_n: largest n for which that guaranteed bound is computed (see `certify.py`).
        verify_max_cells: cells one verifier call may examine before it answers inconclusive (a cell budget,
            not seconds, so the answer does not depend on the machine's speed).
        exclusion: the verified set E excluded by the verifier when `certify_neural` gets no `exclude=`:
            "quadratic" (default: the largest verified sublevel set of the warm-start quadratic `x^T P x`,
            `certify_quadratic`, so V only has to decrease on `{V <= c} \\ E`, away from the SEP where Vdot is
            tiny; falls back to "sep" when no level of the quadratic verifies) or "sep" (the small SEP
            neighbourhood, `sep_neighbourhood`).
        quadratic_max_cells: cell budget per verifier call of that quadratic bisection.
        quadratic_rel_tol: relative tolerance of that bisection (`largest_level`).
        warm_start: which verified quadratic certificate of a `certroa run` the neural stage starts from and
            excludes: "quadratic" (the optimised one) or "lqr" (a smaller exclusion: more of the set to prove,
            less of it already covered).  Read by the pipeline; `certify_neural` itself takes `P=` and
            `exclude=`.
    """

    table: ClassVar[str] = "neural"

    widths: tuple[int, ...] | None = ranged(None, ge=1)
    out: int | None = ranged(None, ge=1)
    eps: float = ranged(1e-3, gt=0)
    R: float | None = ranged(None, gt=0)
    R_scale: float = ranged(1.5, gt=0)
    R_window: float | None = ranged(None, ge=0)
    R_growth: float = ranged(1.5, gt=1)
    R_rounds: int | None = ranged(None, ge=0)
    R_cegis_rounds: int = ranged(1, ge=0)
    R_levels: int = ranged(3, ge=0)
    R_min_gain: float = ranged(0.02, ge=0)
    R_max: float | None = ranged(None, gt=0)
    union: bool = True
    training: Literal["auto", "lyapunov", "zubov"] = "auto"
    zubov_mu: float = ranged(0.1, gt=0)
    zubov_trajectories: int = ranged(6000, ge=10)
    zubov_collocation: int = ranged(4096, ge=1)
    zubov_pde_weight: float = ranged(0.1, ge=0)
    zubov_residual: Literal["relative", "absolute"] = "relative"
    zubov_dt: float | None = ranged(None, gt=0)
    zubov_level_quantile: float = ranged(0.0, ge=0, le=1)
    bounds: Literal["affine", "crown", "affine+crown"] = "crown"
    seed: int = 0
    samples: int = ranged(8192, ge=1)
    sphere_samples: int = ranged(1024, ge=1)
    resample: int = ranged(100, ge=1)
    warm_steps: int = ranged(300, ge=0)
    steps: int | None = ranged(None, ge=0)
    lr: float = ranged(3e-3, gt=0)
    rate: float = ranged(0.02, ge=0)
    fill: float = ranged(0.02, ge=0)
    temperature: float = ranged(0.05, gt=0)
    collar: float = ranged(0.1, ge=0)
    cegis_rounds: int | None = ranged(None, ge=0)
    cex_weight: float = ranged(4.0, ge=0)
    falsify_samples: int = ranged(200_000, ge=0)
    levels: int = ranged(12, ge=0)
    sphere_cells: int = ranged(40_000, ge=1)
    sphere_bound_max_n: int = ranged(3, ge=0)
    verify_max_cells: int = ranged(300_000, ge=1)
    exclusion: Literal["quadratic", "sep"] = "quadratic"
    quadratic_max_cells: int = ranged(MAX_CELLS, ge=1)
    quadratic_rel_tol: float = ranged(0.1, gt=0)
    warm_start: Literal["quadratic", "lqr"] = "quadratic"

    def _relations(self) -> list[str]:
        ok = self.widths is None or len(self.widths) > 0
        return [] if ok else ["widths must name at least one hidden layer, e.g. [16, 16]"]

    @property
    def resolved(self) -> bool:
        """Every by-dimension field is set (`resolve` has run, or the caller gave them all)."""
        return self.training != "auto" and all(getattr(self, k) is not None for k in BY_DIMENSION[1:])

    def resolve(self, system) -> "NeuralSettings":
        """A copy with `training = "auto"` and every None of `BY_DIMENSION` filled in from the state dimension
        (`DEFAULTS_BY_DIMENSION`, the largest key <= n); a value given by the case file or the caller is kept.
        The radius R itself is chosen by `certify_neural` (`radius.initial`: warm-start set and window)."""
        dims = sorted(DEFAULTS_BY_DIMENSION)
        by_n = DEFAULTS_BY_DIMENSION[max([d for d in dims if d <= int(system.n)], default=dims[0])]
        given = {k: getattr(self, k) for k in BY_DIMENSION}
        given["training"] = None if self.training == "auto" else self.training
        return replace(self, **{k: by_n[k] if v is None else v for k, v in given.items()})
