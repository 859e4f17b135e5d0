"""`OracleSettings`: every number that changes an oracle label, with the paper preset and the T_max rule.

Label (paper eq. oracle, docs/model.md section 5):

    y = 1{ sup_{t <= T_max} ||x(t)||_2 < rho_max  and  ||x(T_max)||_2 < eps_s }.

The paper gives no T_max.  When `t_max` is None it is set from the linearisation `A = Df(0)`:

    T_max = ln(safety * kappa(V) * rho_max / eps_s) / alpha,

with `alpha = system.slowest_decay_rate` (min -Re lambda(A)) and `kappa(V)` the 2-norm condition number of
the eigenvector matrix of A, so that `||exp(A t)|| <= kappa e^{-alpha t}`.  It is the time the linear envelope
needs to bring a state of norm rho_max down to `eps_s / safety`: a trajectory that has reached the linear
regime well before T_max is decided with a `safety`-fold margin on eps_s.  Every paper case has alpha = 0.05 1/s,
so T_max is 140-190 s (case1 142 s, case2 164 s, case3 182 s with the default safety 10).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar, Literal, get_args

import numpy as np

from certroa.errors import ConfigError
from certroa.settings.base import Settings, ranged

Backend = Literal["torch", "numpy"]
BACKENDS = get_args(Backend)


@dataclass(frozen=True)
class OracleSettings(Settings):
    """Settings of the simulation oracle (all written into every result as `settings`).

    Attributes:
        rho_max: divergence radius; leaving `||x|| < rho_max` at any step end labels the state unstable.
        eps_s: settling radius; stable needs `||x(T_max)|| < eps_s`.
        t_max: horizon in seconds; None -> the rule of the module docstring.
        t_max_safety: the `safety` factor of that rule.
        rtol, atol: per-component error tolerances of the embedded Runge-Kutta pair (Dormand-Prince 5(4)):
            a step is accepted when the RMS of `err_i / (atol + rtol * max(|x_i|, |x_i'|))` is <= 1.
        max_steps: accepted + rejected steps allowed per trajectory before `OracleError`.
        backend: vector-field evaluator of the batch: `torch` (CPU, one thread; fastest measured) or `numpy`.
    """

    table: ClassVar[str] = "oracle"

    rho_max: float = ranged(5.0, gt=0)
    eps_s: float = ranged(0.05, gt=0)
    t_max: float | None = ranged(None, gt=0)
    t_max_safety: float = ranged(10.0, ge=1)
    rtol: float = ranged(1e-7, gt=0, lt=1)
    atol: float = ranged(1e-9, gt=0)
    max_steps: int = ranged(200_000, ge=1)
    backend: Backend = "torch"

    def _relations(self) -> list[str]:
        if not self.eps_s < self.rho_max:
            return [f"need eps_s < rho_max, got eps_s={self.eps_s}, rho_max={self.rho_max}"]
        return []

    @classmethod
    def paper(cls) -> "OracleSettings":
        """The paper preset: rho_max = 5, eps_s = 0.05 (T_max by the rule; the paper gives none)."""
        return cls(rho_max=5.0, eps_s=0.05)

    @classmethod
    def from_system(cls, system, **overrides) -> "OracleSettings":
        """The system's `[oracle]` settings with `overrides` on top, resolved for `system` (concrete `t_max`)."""
        return super().from_system(system, **overrides).resolved(system)

    def t_max_rule(self, system) -> float:
        """T_max from the module docstring's rule for `system` (seconds)."""
        alpha = float(system.slowest_decay_rate)
        if not alpha > 0:
            raise ConfigError(f"{system.name}: slowest decay rate {alpha} is not positive; set t_max explicitly")
        _, V = np.linalg.eig(system.A)
        kappa = float(np.linalg.cond(V))
        if not math.isfinite(kappa) or kappa > 1e8:
            raise ConfigError(f"{system.name}: Df(0) is (nearly) defective, the eigenvector envelope is useless; "
                              "set [oracle] t_max explicitly")
        return math.log(self.t_max_safety * kappa * self.rho_max / self.eps_s) / alpha

    def resolved(self, system) -> "OracleSettings":
        """A copy with a concrete `t_max` for `system`."""
        if self.t_max is not None:
            return self
        return replace(self, t_max=float(self.t_max_rule(system)))
