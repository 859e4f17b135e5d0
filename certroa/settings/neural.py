"""Settings of the neural certificate (training, verification ball, CEGIS), with the paper presets.

A case file may set any field in its `[neural]` table (`System.settings.neural`); explicit keyword arguments
to `certify_neural` or `NeuralSettings.from_system` win over the case file.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

from certroa.settings.base import Settings, ranged
from certroa.settings.certificate import MAX_CELLS


@dataclass(frozen=True)
class NeuralSettings(Settings):
    """Every number that changes the neural certificate.

    Attributes:
        widths: neurons per hidden layer of phi (paper Case I: 16 per layer, two hidden layers).
        out: output dimension of phi (None: `max(n, widths[-1])`).
        eps: weight of `eps ||x||^2` in V (positive definiteness, bounded sublevel sets).
        R: radius of the verification ball B_R (paper Case I: 0.5; Cases II/III not given by the paper).
        seed: seed of the initial weights and of every sample drawn in training.
        samples: training states drawn uniformly in B_R (redrawn every `resample` steps).
        sphere_samples: states drawn on the sphere ||x|| = R for the soft minimum of V there.
        resample: steps between redraws of the training states.
        warm_steps: Adam steps fitting V to the quadratic warm start `x^T P x` before the Lyapunov loss.
        steps: Adam steps of the Lyapunov loss per CEGIS round (round 0 and after each refutation).
        lr: Adam learning rate.
        rate: decay margin of the training loss, `Vdot <= -rate * V` (the linearisation of every paper case
            decays at 0.05 1/s, so V of any quadratic decays no faster than 0.1 V; keep `rate` below that).
        fill: weight of the term that pushes the sublevel set `{V <= min_{||x||=R} V}` to fill the ball.
        temperature: softness of the inside indicator and of the fill log-excess (relative to the level).
        collar: the decrease is trained on `{V <= (1 + collar) c_R}`, a collar beyond the claimed level.
        cegis_rounds: verifier calls with counterexamples fed back before giving up.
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

    widths: tuple[int, ...] = ranged((16, 16), ge=1)
    out: int | None = ranged(None, ge=1)
    eps: float = ranged(1e-3, gt=0)
    R: float = ranged(0.5, gt=0)
    seed: int = 0
    samples: int = ranged(8192, ge=1)
    sphere_samples: int = ranged(1024, ge=1)
    resample: int = ranged(100, ge=1)
    warm_steps: int = ranged(300, ge=0)
    steps: int = ranged(1500, ge=0)
    lr: float = ranged(3e-3, gt=0)
    rate: float = ranged(0.02, ge=0)
    fill: float = ranged(0.02, ge=0)
    temperature: float = ranged(0.05, gt=0)
    collar: float = ranged(0.1, ge=0)
    cegis_rounds: int = ranged(6, ge=0)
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
        return [] if self.widths else ["widths must name at least one hidden layer, e.g. [16, 16]"]
