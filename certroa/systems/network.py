"""N virtual-synchronous-machine GFM units coupled by lines, reduced to the centre-of-inertia frame.

Per unit i (paper eqs. swing1-Pe):   delta_i' = w_i,   M_i w_i' = P_i - Pe_i - D_i w_i,
    Pe_i = sum_j E_i E_j (G_ij cos d_ij + B_ij sin d_ij),   Y = G + jB the admittance at the unit nodes:
    the unit-to-unit lines (plus optional shunts), or, for a case with buses, the bus network of lines,
    transformers, loads and shunts Kron-reduced to the units' internal EMF nodes (`kron.py`,
    docs/networks.md).  COI reduction (the paper's appendix with P_j^e in the sum, docs/model.md):
    M_i nu_i' = (P_i - Pe_i - D_i nu_i) - (M_i / M_T) sum_j (P_j - Pe_j - D_j nu_j),  i < N,
    Dd_N = -sum_{i<N} M_i Dd_i / M_N,   nu_N = -sum_{i<N} M_i nu_i / M_N.
State `x = [Dd_1..Dd_{N-1}, nu_1..nu_{N-1}]`, angles measured from the post-fault SEP.
The frame is closed only for a uniform ratio D_i / M_i (the common mode then drops out).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from certroa.errors import CaseError, ModelError
from certroa.systems.kron import Bus, unit_node_admittance
from certroa.systems.system import EvaluationSettings, System, symbols


@dataclass(frozen=True)
class Unit:
    H: float
    D: float
    E: float
    P: float
    G_shunt: float = 0.0
    B_shunt: float = 0.0
    bus: int | None = None  # terminal bus id (cases with buses); None: the unit is bus number = its own number
    X_int: float = 0.0      # internal reactance between the EMF node and the terminal bus (X'd, GFM coupling)

    @property
    def M(self) -> float:
        return 2.0 * self.H


@dataclass(frozen=True)
class Line:
    src: int  # 1-based unit numbers, as in case files
    dst: int
    R: float
    X: float
    B_half: float = 0.0  # half line-charging susceptance at each end (pi model)
    tap: float = 1.0     # off-nominal turns ratio of a transformer at the `from` end (MATPOWER TAP)
    shift: float = 0.0   # its phase shift in degrees (MATPOWER SHIFT)


def admittance(units: list[Unit], lines: list[Line], buses: list[Bus] | None = None,
               name: str = "network") -> np.ndarray:
    """Admittance matrix `Y` (N x N complex) at the unit nodes; `buses=None` is the unit-to-unit form."""
    units, buses = _with_buses(units, buses)
    return unit_node_admittance(units, lines, buses, name)


def _with_buses(units: list[Unit], buses: list[Bus] | None) -> tuple[list[Unit], list[Bus]]:
    """Without buses every unit is its own bus (id = unit number, no load)."""
    if buses is not None:
        return units, buses
    return [replace(u, bus=k) for k, u in enumerate(units, 1)], [Bus(k) for k in range(1, len(units) + 1)]


def validate(units: list[Unit], lines: list[Line], name: str, buses: list[Bus] | None = None) -> None:
    """Raise `CaseError` / `ModelError` with the fix for a malformed network (lines name bus ids, or unit
    numbers when `buses` is None)."""
    N = len(units)
    if N < 2:
        raise CaseError(f"{name}: a network needs at least 2 units (use kind = \"smib\" for one)")
    for k, u in enumerate(units, 1):
        if not u.H > 0:
            raise CaseError(f"{name}: unit {k} has H = {u.H}; inertia must be positive")
        if u.D < 0:
            raise CaseError(f"{name}: unit {k} has D = {u.D}; damping must be non-negative")
        if not u.E > 0:
            raise CaseError(f"{name}: unit {k} has E = {u.E}; voltage magnitude must be positive")
        if u.X_int < 0:
            raise CaseError(f"{name}: unit {k} has X_int = {u.X_int}; the internal reactance must be >= 0")
    if buses is None and any(u.bus is not None for u in units):
        raise CaseError(f"{name}: a unit names a bus, but the case declares no buses; add [[system.bus]] tables "
                        "(then lines join bus ids) or drop the unit's bus key")
    word = "unit" if buses is None else "bus"
    ids = list(range(1, N + 1)) if buses is None else _validate_buses(units, buses, name)
    seen = set()
    for ln in lines:
        for end in (ln.src, ln.dst):
            if end not in ids:
                where = f"units are numbered 1..{N}" if buses is None else "no [[system.bus]] has that id"
                raise CaseError(f"{name}: line {ln.src}-{ln.dst} names {word} {end}, but {where}")
        if ln.src == ln.dst:
            raise CaseError(f"{name}: line {ln.src}-{ln.dst} connects a {word} to itself; use a shunt instead")
        if ln.R == 0 and ln.X == 0:
            raise CaseError(f"{name}: line {ln.src}-{ln.dst} has zero impedance (R = X = 0); merge the two {word}s "
                            "or give the line an impedance")
        if not ln.tap > 0:
            raise CaseError(f"{name}: line {ln.src}-{ln.dst} has tap = {ln.tap}; a turns ratio must be positive")
        key = frozenset((ln.src, ln.dst))
        if key in seen and buses is None:  # data with buses may hold parallel lines and transformers
            raise CaseError(f"{name}: duplicate line {ln.src}-{ln.dst}; combine parallel lines into one equivalent")
        seen.add(key)
    _check_connected(ids, lines, word, name)
    ratios = np.array([u.D / u.M for u in units])
    if np.ptp(ratios) > 1e-9 * max(1.0, float(np.max(np.abs(ratios)))):
        raise ModelError(f"{name}: damping-to-inertia ratios D_i/M_i differ ({np.round(ratios, 6).tolist()}); the "
                         "COI-reduced model is autonomous only for a uniform ratio (docs/model.md section 2). "
                         "Use equal D_i/M_i.")


def _validate_buses(units: list[Unit], buses: list[Bus], name: str) -> list[int]:
    ids = [b.id for b in buses]
    if len(set(ids)) != len(ids):
        raise CaseError(f"{name}: bus ids must be unique, got {sorted(ids)}")
    for b in buses:
        if not b.V_load > 0:
            raise CaseError(f"{name}: bus {b.id} has V_load = {b.V_load}; the load voltage must be positive")
    direct = set()
    for k, u in enumerate(units, 1):
        if u.bus not in ids:
            raise CaseError(f"{name}: unit {k} sits on bus {u.bus}, but no [[system.bus]] has that id; every unit of a "
                            "case with buses needs bus = <id>")
        if u.X_int == 0:
            if u.bus in direct:
                raise CaseError(f"{name}: two units sit on bus {u.bus} with X_int = 0, so their EMFs would be joined "
                                "by a short circuit; give them internal reactances X_int > 0")
            direct.add(u.bus)
    return ids


def _check_connected(ids: list[int], lines: list[Line], word: str, name: str) -> None:
    """Breadth-first search from the first node over the lines."""
    adj = {i: set() for i in ids}
    for ln in lines:
        adj[ln.src].add(ln.dst)
        adj[ln.dst].add(ln.src)
    reached, todo = {ids[0]}, [ids[0]]
    while todo:
        for j in adj[todo.pop()] - reached:
            reached.add(j)
            todo.append(j)
    if len(reached) != len(ids):
        missing = sorted(set(adj) - reached)
        raise CaseError(f"{name}: the network is disconnected ({word}s {missing} are not reachable from {word} "
                        f"{ids[0]}); add lines or split the case")


def _reduced_rhs(units, G, B, dd_abs, nu_full):
    """Reduced accelerations nu_i' (i < N) for full COI angle and frequency vectors (CasADi or numpy)."""
    N = len(units)
    M = [u.M for u in units]
    MT = sum(M)
    E = [u.E for u in units]
    lib = ca if isinstance(dd_abs[0], ca.SX) else np
    Pe = []
    for i in range(N):
        s = E[i] * E[i] * G[i, i]
        for j in range(N):
            if j != i and (G[i, j] != 0 or B[i, j] != 0):
                dij = dd_abs[i] - dd_abs[j]
                s = s + E[i] * E[j] * (G[i, j] * lib.cos(dij) + B[i, j] * lib.sin(dij))
        Pe.append(s)
    acc = [units[j].P - Pe[j] - units[j].D * nu_full[j] for j in range(N)]
    total = acc[0]
    for a in acc[1:]:
        total = total + a
    return [(acc[i] - M[i] / MT * total) / M[i] for i in range(N - 1)]


def _recover_last(units, v):
    M = [u.M for u in units]
    s = M[0] * v[0]
    for i in range(1, len(units) - 1):
        s = s + M[i] * v[i]
    return -s / M[-1]


def find_sep(units, G, B, name: str, tol: float = 1e-12, max_iter: int = 100) -> np.ndarray:
    """COI angles of the post-fault SEP (N,), by damped Newton from zero angles (docs/model.md section 2)."""
    N = len(units)
    th = ca.SX.sym("th", N - 1)
    full = [th[i] for i in range(N - 1)]
    full.append(_recover_last(units, full))
    zeros = [0.0] * N
    res = ca.vertcat(*_reduced_rhs(units, G, B, full, zeros))
    F = ca.Function("res", [th], [res, ca.jacobian(res, th)])
    z = np.zeros(N - 1)
    r, J = (np.asarray(v, dtype=float) for v in F(z))
    for _ in range(max_iter):
        if np.max(np.abs(r)) < tol:
            break
        try:
            step = np.linalg.solve(J.reshape(N - 1, N - 1), -r.ravel())
        except np.linalg.LinAlgError:
            break
        t = 1.0
        while t > 1e-6:  # backtracking keeps Newton from jumping to another equilibrium branch
            z_new = z + t * step
            r_new, J_new = (np.asarray(v, dtype=float) for v in F(z_new))
            if np.linalg.norm(r_new) < np.linalg.norm(r):
                break
            t *= 0.5
        z, r, J = z_new, r_new, J_new
    resid = float(np.max(np.abs(r)))
    if not resid < 1e-10:
        raise ModelError(f"{name}: no equilibrium found from zero angles (residual {resid:.3g}); the setpoints "
                         "P_i are likely beyond the network's transfer capability. Reduce them or strengthen lines.")
    return np.append(z, _recover_last(units, list(z)))


def network(units: list[Unit], lines: list[Line], name: str = "network",
            evaluation: EvaluationSettings | None = None, settings: dict | None = None,
            buses: list[Bus] | None = None) -> System:
    """Build the COI-reduced network system, SEP shifted to the origin; n = 2(N-1).

    `buses=None`: lines join units (every unit is its own bus).  Otherwise lines join bus ids, each unit
    sits on `unit.bus` behind `unit.X_int`, and the load buses are Kron-reduced away (`kron.py`).
    """
    validate(units, lines, name, buses)
    N = len(units)
    Y = admittance(units, lines, buses, name)
    G, B = Y.real, Y.imag
    sep = find_sep(units, G, B, name)
    x = symbols(2 * (N - 1))
    dd = [x[i] for i in range(N - 1)]
    nu = [x[N - 1 + i] for i in range(N - 1)]
    dd_abs = [dd[i] + sep[i] for i in range(N - 1)]
    dd_abs.append(_recover_last(units, dd) + sep[-1])
    nu_full = nu + [_recover_last(units, nu)]
    f = ca.vertcat(*nu, *_reduced_rhs(units, G, B, dd_abs, nu_full))
    names = [f"Δδ{i + 1}" for i in range(N - 1)] + [f"ν{i + 1}" for i in range(N - 1)]
    state_units = ["rad"] * (N - 1) + ["rad/s"] * (N - 1)  # delta' = omega with t in s: omega in rad/s
    meta = {"kind": "network", "N": N,
            "units": [u.__dict__ for u in units], "lines": [ln.__dict__ for ln in lines],
            "sep_angles": sep.tolist(), "sep_label": "COI angles of the SEP (rad)",
            "Y": {"G": G.tolist(), "B": B.tolist()}}
    if buses is not None:
        meta["buses"] = [b.__dict__ for b in buses]
    return System(x, f, name, state_names=names, evaluation=evaluation, meta=meta, settings=settings,
                  state_units=state_units)


def recover_full_state(system: System, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Full COI angle deviations and frequencies (m, N) from reduced states (m, n), by eq. coi_recover."""
    units = [Unit(**{k: v for k, v in u.items()}) for u in system.meta["units"]]
    N = len(units)
    X = np.asarray(X, dtype=float)
    M = np.array([u.M for u in units])
    dd, nu = X[:, : N - 1], X[:, N - 1:]
    ddN = -(dd @ M[:-1]) / M[-1]
    nuN = -(nu @ M[:-1]) / M[-1]
    return np.column_stack([dd, ddN]), np.column_stack([nu, nuN])
