"""Case data and coordinate maps between certroa's reduced COI state and ANDES' machine states (numpy only).

See the package docstring for the swing-equation mapping; `SwingScale` holds its constants.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from certroa.errors import ModelError
from certroa.systems.network import Line, Unit, admittance


@dataclass(frozen=True)
class SwingScale:
    """Clock and unit change between certroa's swing equation and ANDES' (`kappa = sqrt(2 pi fn)`).

    Attributes:
        fn: rated frequency of the ANDES devices (Hz).
    """

    fn: float = 60.0

    @property
    def kappa(self) -> float:
        """certroa seconds per ANDES second, and certroa frequency per p.u. speed deviation."""
        return math.sqrt(2.0 * math.pi * self.fn)

    def andes_damping(self, D: np.ndarray) -> np.ndarray:
        """ANDES `D` (p.u. power per p.u. speed) of a certroa damping `D` (p.u. power per rad/s)."""
        return self.kappa * np.asarray(D, float)


@dataclass(frozen=True)
class GridData:
    """A certroa network or SMIB case as buses, lines and units (0-based bus numbers).

    Attributes:
        kind: "network" or "smib".
        H, D, E, P, G_shunt, B_shunt: `(N,)` unit data; unit i sits at bus i.
        lines: `(src, dst, R, X, B_half)` per line; for a SMIB case bus 1 is the infinite bus.
        sep: `(N,)` unit angles at the SEP (COI angles for a network, `delta_s` for a SMIB case).
        Pe_sep: `(N,)` electrical power of every unit at the SEP (the power flow's injections).
        v_inf: voltage of the infinite bus (SMIB), None for a network.
    """

    kind: str
    H: np.ndarray
    D: np.ndarray
    E: np.ndarray
    P: np.ndarray
    G_shunt: np.ndarray
    B_shunt: np.ndarray
    lines: tuple[tuple[int, int, float, float, float], ...]
    sep: np.ndarray
    Pe_sep: np.ndarray
    v_inf: float | None = None

    @property
    def N(self) -> int:
        return int(self.H.size)

    @property
    def M(self) -> np.ndarray:
        return 2.0 * self.H

    @property
    def n_buses(self) -> int:
        return self.N + (1 if self.kind == "smib" else 0)


def grid_data(system) -> GridData:
    """`GridData` of a certroa network or SMIB `System` (from `system.meta`)."""
    kind = system.meta.get("kind")
    if kind == "smib":
        p = system.meta["params"]
        ds = float(system.meta["sep_angles"][0])
        one = np.ones(1)
        # Pmax = E V / X with E = V = 1; the angle of the infinite bus is 0.
        return GridData("smib", one * p["M"] / 2.0, one * p["D"], one, one * p["Pm"], 0 * one, 0 * one,
                        ((0, 1, 0.0, 1.0 / p["Pmax"], 0.0),), one * ds, one * p["Pmax"] * math.sin(ds), 1.0)
    if kind == "network":
        units = [Unit(**u) for u in system.meta["units"]]
        lines = [Line(**ln) for ln in system.meta["lines"]]
        sep = np.asarray(system.meta["sep_angles"], float)
        Y = admittance(units, lines)
        E = np.array([u.E for u in units])
        V = E * np.exp(1j * sep)
        Pe = (V * np.conj(Y @ V)).real
        arr = lambda key: np.array([getattr(u, key) for u in units], float)  # noqa: E731
        return GridData("network", arr("H"), arr("D"), E, arr("P"), arr("G_shunt"), arr("B_shunt"),
                        tuple((ln.src - 1, ln.dst - 1, ln.R, ln.X, ln.B_half) for ln in lines), sep, Pe)
    raise ModelError(f"{system.name}: ANDES builds a network or SMIB case (kind {kind!r} given); a generic vector "
                     "field has no power-system data")


def machine_states(grid: GridData, scale: SwingScale, X) -> tuple[np.ndarray, np.ndarray]:
    """ANDES initial angles `delta (m, N)` (rad) and speed deviations `omega - 1 (m, N)` (p.u.) of reduced
    states `X (m, n)`: the COI angle reference is 0 and the COI speed deviation is 0.  Unit N is recovered
    from the COI constraints as in `certroa.systems.network.recover_full_state` (eq. coi_recover)."""
    X = np.atleast_2d(np.asarray(X, float))
    if grid.kind == "smib":
        return grid.sep + X[:, :1], X[:, 1:2] / scale.kappa
    N, M = grid.N, grid.M
    dd, nu = X[:, :N - 1], X[:, N - 1:]
    dd = np.column_stack([dd, -(dd @ M[:-1]) / M[-1]])
    nu = np.column_stack([nu, -(nu @ M[:-1]) / M[-1]])
    return grid.sep + dd, nu / scale.kappa


def reduced_states(grid: GridData, scale: SwingScale, delta, dw) -> np.ndarray:
    """certroa's reduced states `(k, n)` from ANDES angles `delta (k, N)` and speed deviations `dw (k, N)`.

    Network: `dd_i = delta_i - delta_COI - sep_i`, `nu_i = kappa (dw_i - dw_COI)`, COI weights `M_i = 2 H_i`,
    units 1..N-1 kept.  SMIB: `[delta - delta_s, kappa dw]` (the infinite bus sits at angle 0).
    """
    delta, w = np.asarray(delta, float), scale.kappa * np.asarray(dw, float)
    if grid.kind == "smib":
        return np.column_stack([delta[:, 0] - grid.sep[0], w[:, 0]])
    M = grid.M
    coi = (delta @ M) / M.sum()
    w_coi = (w @ M) / M.sum()
    dd = delta - coi[:, None] - grid.sep
    nu = w - w_coi[:, None]
    return np.column_stack([dd[:, :-1], nu[:, :-1]])
