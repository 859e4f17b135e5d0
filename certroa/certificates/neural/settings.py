"""Settings of the neural certificate (training, verification ball, CEGIS), with the paper presets.

A case file may override any field in its `[neural]` table (`System.settings["neural"]`); explicit keyword
arguments to `NeuralSettings.for_system` win over the case file.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from certroa.errors import ConfigError
from certroa.stage_table import stage_table


@dataclass(frozen=True)
class NeuralSettings:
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

    widths: tuple[int, ...] = (16, 16)
    out: int | None = None
    eps: float = 1e-3
    R: float = 0.5
    seed: int = 0
    samples: int = 8192
    sphere_samples: int = 1024
    resample: int = 100
    warm_steps: int = 300
    steps: int = 1500
    lr: float = 3e-3
    rate: float = 0.02
    fill: float = 0.02
    temperature: float = 0.05
    collar: float = 0.1
    cegis_rounds: int = 6
    cex_weight: float = 4.0
    falsify_samples: int = 200_000
    levels: int = 12
    sphere_cells: int = 40_000
    sphere_bound_max_n: int = 3
    verify_max_cells: int = 300_000
    exclusion: str = "quadratic"
    quadratic_max_cells: int = 1_000_000
    quadratic_rel_tol: float = 0.1
    warm_start: str = "quadratic"

    def __post_init__(self):
        if not self.widths or min(self.widths) < 1:
            raise ConfigError(f"neural.widths must be positive integers, got {self.widths}")
        for name in ("eps", "R", "lr", "temperature"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"neural.{name} must be > 0, got {getattr(self, name)}")
        if self.warm_start not in ("quadratic", "lqr"):
            raise ConfigError(f"neural.warm_start must be 'quadratic' or 'lqr', got {self.warm_start!r}")
        if self.exclusion not in ("quadratic", "sep"):
            raise ConfigError(f"neural.exclusion must be 'quadratic' or 'sep', got {self.exclusion!r}")
        if not (self.verify_max_cells >= 1 and self.quadratic_max_cells >= 1 and self.quadratic_rel_tol > 0):
            raise ConfigError("neural.verify_max_cells, neural.quadratic_max_cells must be >= 1 and "
                              "neural.quadratic_rel_tol > 0")
        for name in ("samples", "sphere_samples", "resample"):
            if getattr(self, name) < 1:
                raise ConfigError(f"neural.{name} must be >= 1, got {getattr(self, name)}")
        for name in ("warm_steps", "steps", "cegis_rounds", "levels"):
            if getattr(self, name) < 0:
                raise ConfigError(f"neural.{name} must be >= 0, got {getattr(self, name)}")
        if self.rate < 0 or self.fill < 0 or self.cex_weight < 0 or self.collar < 0:
            raise ConfigError("neural.rate, neural.fill, neural.cex_weight and neural.collar must be >= 0")

    @classmethod
    def for_system(cls, system, **overrides) -> "NeuralSettings":
        """Defaults, then the case file's `[neural]` table, then `overrides`."""
        table = stage_table(system, "neural", cls, overrides)
        if "widths" in table:
            table["widths"] = tuple(int(w) for w in table["widths"])
        return replace(cls(), **table)

    def as_dict(self) -> dict:
        return asdict(self)
