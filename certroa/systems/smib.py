"""Single GFM unit against an infinite bus (paper eq. smib), in SEP-shifted coordinates.

    x1' = x2,   x2' = (Pm - Pmax sin(x1 + delta_s) - D x2) / M,   delta_s = arcsin(Pm / Pmax).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from certroa.errors import CaseError, ModelError
from certroa.systems.system import EvaluationSettings, System, symbols


def smib(M: float, D: float, Pm: float, Pmax: float, name: str = "smib",
         evaluation: EvaluationSettings | None = None, settings: dict | None = None) -> System:
    """Build the SMIB system.

    Args:
        M: inertia constant (p.u., `M = 2H`), > 0.
        D: damping (p.u.), > 0 for an asymptotically stable SEP.
        Pm: mechanical / setpoint power (p.u.).
        Pmax: peak electrical power `E V / X` (p.u.), > |Pm|.
    """
    if not M > 0:
        raise CaseError(f"{name}: inertia M must be positive (got {M}); M = 2H in per unit")
    if D < 0:
        raise CaseError(f"{name}: damping D must be non-negative (got {D})")
    if not Pmax > 0:
        raise CaseError(f"{name}: Pmax must be positive (got {Pmax})")
    if abs(Pm) >= Pmax:
        raise ModelError(f"{name}: no stable equilibrium since |Pm| = {abs(Pm)} >= Pmax = {Pmax}; "
                         "reduce the setpoint or raise Pmax")
    delta_s = float(np.arcsin(Pm / Pmax))
    x = symbols(2)
    f = ca.vertcat(x[1], (Pm - Pmax * ca.sin(x[0] + delta_s) - D * x[1]) / M)
    meta = {"kind": "smib", "params": {"M": M, "D": D, "Pm": Pm, "Pmax": Pmax},
            "sep_angles": [delta_s], "sep_label": "delta_s (rad)"}
    return System(x, f, name, state_names=["Δδ", "ω"], state_units=["rad", "rad/s"],
                  evaluation=evaluation, meta=meta, settings=settings)
