"""AC power flow of a `PowerCase` by Newton-Raphson in polar coordinates (MATPOWER's `newtonpf`).

Unknowns: the angles of PV and PQ buses and the magnitudes of PQ buses; the reference bus holds its angle (0)
and generator setpoint `Vg`, a PV bus holds `Vg`; a generator on a PQ bus injects its scheduled `Pg + j Qg`.
With `S = V conj(Y V)` and mismatch `F = [Re(S - S_sch)[pv+pq], Im(S - S_sch)[pq]]`, each step solves
`J dx = -F` with MATPOWER's derivatives

    dS/dVa = j diag(V) conj(diag(I) - Y diag(V)),   dS/dVm = diag(V) conj(Y diag(V/|V|)) + conj(diag(I)) diag(V/|V|).

Generator reactive limits are not enforced (MATPOWER's and pandapower's default).  Written by hand because
pandapower's `runpp` solves a pandapower net, not MATPOWER data, and hands its per-unit results back only
through private attributes; a dense Newton is plenty for the tens of buses certroa can certify.  It uses the
branch and shunt stamps of the certroa model itself (`certroa.systems.kron`), so the power flow and the
reduced network are the same network; the tests check both against pandapower's `runpp` and `makeYbus`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certroa.errors import CaseError, ModelError
from certroa.interop.network_data import PowerCase
from certroa.systems.kron import branch_stamp, node_admittance


@dataclass(frozen=True)
class PowerFlow:
    """A solved operating point: bus voltages `V` `(B,)` complex, generator outputs `Sg` `(G,)` complex (p.u.)."""

    V: np.ndarray
    Sg: np.ndarray
    iterations: int
    mismatch: float
    slack_bus: int


def bus_admittance(case: PowerCase) -> np.ndarray:
    """Dense bus admittance `(B, B)` of lines, transformers and bus shunts (loads excluded)."""
    index = {int(b): k for k, b in enumerate(case.bus_ids)}
    stamps = [(index[b.src], index[b.dst], branch_stamp(b.R, b.X, b.B / 2, b.tap, b.shift)) for b in case.branches]
    shunts = [(k, complex(g, b)) for k, (g, b) in enumerate(zip(case.Gs, case.Bs, strict=True)) if g or b]
    return node_admittance(len(case.bus_ids), stamps, shunts)


def solve_power_flow(case: PowerCase, tol: float = 1e-12, max_iter: int = 30) -> PowerFlow:
    """Newton-Raphson from a flat start (|V| = 1 or Vg, angles 0); `tol` on the largest mismatch (p.u.)."""
    index = {int(b): k for k, b in enumerate(case.bus_ids)}
    gen_at = [index[int(b)] for b in case.gen_bus]
    if len(set(gen_at)) != len(gen_at):
        dup = sorted({int(b) for b in case.gen_bus if list(case.gen_bus).count(b) > 1})
        raise CaseError(f"{case.name}: several generators on bus(es) {dup}; their reactive power split is not defined "
                        "by the power flow, so combine them into one generator per bus")
    has_gen = np.zeros(len(case.bus_ids), bool)
    has_gen[gen_at] = True
    ref = np.flatnonzero((case.bus_type == 3) & has_gen)
    if len(ref) != 1:
        raise CaseError(f"{case.name}: need exactly one reference bus (type 3) with an in-service generator, "
                        f"found {len(ref)}")
    pv = np.flatnonzero((case.bus_type == 2) & has_gen)
    pq = np.setdiff1d(np.arange(len(case.bus_ids)), np.concatenate([ref, pv]))
    Y = bus_admittance(case)
    Sg_sched = np.zeros(len(case.bus_ids), complex)
    Sg_sched[gen_at] = case.Pg + 1j * case.Qg  # Qg matters only where the bus is PQ (MATPOWER's rule)
    S_sch = Sg_sched - (case.Pd + 1j * case.Qd)
    Vm = np.ones(len(case.bus_ids))
    Vm[gen_at] = case.Vg
    Va = np.zeros(len(case.bus_ids))
    pvpq = np.concatenate([pv, pq])
    for it in range(max_iter + 1):
        V = Vm * np.exp(1j * Va)
        mis = V * np.conj(Y @ V) - S_sch
        F = np.concatenate([mis.real[pvpq], mis.imag[pq]])
        if np.max(np.abs(F), initial=0.0) < tol:
            break
        if it == max_iter:
            raise ModelError(f"{case.name}: the power flow did not converge in {max_iter} Newton steps (mismatch "
                             f"{np.max(np.abs(F)):.3g} p.u.); check the loading and voltage setpoints")
        I = Y @ V
        dS_dVa = 1j * np.diag(V) @ np.conj(np.diag(I) - Y * V[None, :])
        dS_dVm = np.diag(V) @ np.conj(Y * (V / Vm)[None, :]) + np.conj(np.diag(I)) @ np.diag(V / Vm)
        J = np.block([[dS_dVa.real[np.ix_(pvpq, pvpq)], dS_dVm.real[np.ix_(pvpq, pq)]],
                      [dS_dVa.imag[np.ix_(pq, pvpq)], dS_dVm.imag[np.ix_(pq, pq)]]])
        dx = np.linalg.solve(J, -F)
        Va[pvpq] += dx[: len(pvpq)]
        Vm[pq] += dx[len(pvpq):]
    S_bus = V * np.conj(Y @ V)
    Sg = S_bus[gen_at] + case.Pd[gen_at] + 1j * case.Qd[gen_at]  # what the generator delivers at its bus
    return PowerFlow(V=V, Sg=Sg, iterations=it, mismatch=float(np.max(np.abs(F), initial=0.0)),
                     slack_bus=int(case.bus_ids[ref[0]]))
