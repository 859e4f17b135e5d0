"""The network seen from the unit nodes: bus admittance matrix, then Kron reduction to the internal EMF nodes.

Nodes are the buses (in case-file order) plus one internal EMF node per unit with `X_int > 0`, joined to its
terminal bus by the series admittance `1 / (j X_int)`; a unit with `X_int = 0` is its bus (the bus is kept).
Every branch is a pi model with an ideal transformer `t = tap * exp(j shift)` at its `from` end (MATPOWER
`makeYbus`): with `y = 1 / (R + j X)` and `b = B_half`,

    Y_ff = (y + j b) / |t|^2,   Y_ft = -y / conj(t),   Y_tf = -y / t,   Y_tt = y + j b.

A load bus draws its constant impedance `y_L = (P_load - j Q_load) / V_load^2` (the admittance that draws
`P_load + j Q_load` at voltage magnitude `V_load`, nominal 1 p.u. by default), plus its shunt `G + j B`.
With the kept (unit) nodes K and the eliminated buses E, the currents injected at E are zero, so

    I_K = (Y_KK - Y_KE Y_EE^-1 Y_EK) V_K = Y_red V_K            (Kron reduction, dense).

Written by hand: the formula is three lines of numpy, and no power-system package exposes it for a chosen
set of kept nodes without building its whole network model.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np

from certroa.errors import ModelError


@dataclass(frozen=True)
class Bus:
    """A network bus: `id` (positive integer named by lines and units), load and shunt (p.u. on the case base).

    `P_load`, `Q_load` are drawn at voltage magnitude `V_load` (default 1 p.u., nominal); the load is the
    constant impedance that does so. `G_shunt`, `B_shunt` are the shunt admittance at the bus.
    """

    id: int
    P_load: float = 0.0
    Q_load: float = 0.0
    V_load: float = 1.0
    G_shunt: float = 0.0
    B_shunt: float = 0.0

    def admittance(self) -> complex:
        """Load plus shunt admittance to ground, `(P - j Q) / V^2 + G + j B`."""
        return complex(self.P_load, -self.Q_load) / self.V_load ** 2 + complex(self.G_shunt, self.B_shunt)


def branch_stamp(R: float, X: float, B_half: float = 0.0, tap: float = 1.0, shift: float = 0.0) -> np.ndarray:
    """`[[Y_ff, Y_ft], [Y_tf, Y_tt]]` of one branch (module docstring); `shift` in degrees."""
    y = 1.0 / complex(R, X)
    yb = y + 1j * B_half
    if tap == 1.0 and shift == 0.0:  # plain line: the exact arithmetic of the unit-to-unit form
        return np.array([[yb, -y], [-y, yb]])
    t = tap * cmath.exp(1j * math.radians(shift))
    return np.array([[yb / abs(t) ** 2, -y / t.conjugate()], [-y / t, yb]])


def node_admittance(n_nodes: int, branches, shunts) -> np.ndarray:
    """Dense `(n_nodes, n_nodes)` admittance from `branches` `(i, j, stamp)` and `shunts` `(i, y)` (0-based)."""
    Y = np.zeros((n_nodes, n_nodes), dtype=complex)
    for i, j, st in branches:
        Y[i, i] += st[0, 0]
        Y[j, j] += st[1, 1]
        Y[i, j] += st[0, 1]
        Y[j, i] += st[1, 0]
    for i, y in shunts:
        Y[i, i] += y
    return Y


def kron_reduce(Y: np.ndarray, keep: list[int], name: str = "network") -> np.ndarray:
    """`Y_KK - Y_KE Y_EE^-1 Y_EK` for the kept node indices `keep` (in that order); `(len(keep),)*2` complex."""
    keep = list(keep)
    elim = [i for i in range(Y.shape[0]) if i not in set(keep)]
    Ykk = Y[np.ix_(keep, keep)]
    if not elim:
        return Ykk
    Yee = Y[np.ix_(elim, elim)]
    cond = np.linalg.cond(Yee)
    if not cond < 1e12:
        raise ModelError(f"{name}: the admittance among the eliminated buses is singular (condition number "
                         f"{cond:.3g}); a group of load buses has no path to a unit, or its loads and line charging "
                         "resonate. Check the bus connections and shunts.")
    return Ykk - Y[np.ix_(keep, elim)] @ np.linalg.solve(Yee, Y[np.ix_(elim, keep)])


def unit_node_admittance(units, lines, buses: list[Bus], name: str = "network") -> np.ndarray:
    """Admittance `(N, N)` complex at the unit nodes (unit order) of a validated network (module docstring).

    `units` carry `bus`, `X_int`, `G_shunt`, `B_shunt`; `lines` carry `src`, `dst` (bus ids), `R`, `X`,
    `B_half`, `tap`, `shift`.  A unit's own shunt sits at its bus.
    """
    index = {b.id: k for k, b in enumerate(buses)}
    n = len(buses)
    branches = [(index[ln.src], index[ln.dst], branch_stamp(ln.R, ln.X, ln.B_half, ln.tap, ln.shift))
                for ln in lines]
    shunts = [(index[b.id], b.admittance()) for b in buses if b.admittance() != 0]
    keep = []
    for u in units:
        k = index[u.bus]
        if u.G_shunt != 0 or u.B_shunt != 0:
            shunts.append((k, complex(u.G_shunt, u.B_shunt)))
        if u.X_int == 0:
            keep.append(k)
        else:  # the internal EMF node behind the coupling reactance
            branches.append((n, k, branch_stamp(0.0, u.X_int)))
            keep.append(n)
            n += 1
    return kron_reduce(node_admittance(n, branches, shunts), keep, name)
