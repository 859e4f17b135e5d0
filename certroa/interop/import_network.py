"""Standard power-flow data + GFM parameters -> a certroa network case file whose SEP is the power-flow point.

Every generator becomes a GFM unit: an EMF `E_i` behind its internal reactance `X_int` at its terminal bus.
From the power flow (terminal voltage `V_t`, generator output `S_g = P_g + j Q_g`):

    I_g = conj(S_g / V_t),   E_i = |V_t + j X_int I_g|,   P_i = P_g   (X_int is lossless: the EMF delivers P_g).

Loads become constant impedances that draw their scheduled `P_d + j Q_d` at the power-flow voltage
(`V_load = |V|` of the solution), not at nominal voltage: only then does the Kron-reduced network reproduce the
power-flow currents, so that the reduced model's SEP has the power-flow EMF angles (relative, COI frame).  At
nominal voltage every load would draw `|V|^2` times its schedule and the equilibrium would move.
Units are numbered in the order of their bus ids, except that the unit with the largest inertia is last: the
COI constraints eliminate the last unit, and the heaviest one moves least.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import date

import numpy as np

from certroa.errors import CaseError, ModelError
from certroa.interop.gfm_table import GfmTable, read_gfm_table
from certroa.interop.network_data import PowerCase, read_network_data
from certroa.interop.power_flow import PowerFlow, solve_power_flow
from certroa.systems.case_writer import Block, render

#: SEP of the reduced model vs power-flow EMF angles (rad): the import refuses a case file beyond this.
SEP_TOL = 1e-8


def _num(x) -> float:
    """15 significant digits: 0.976 stays 0.976 (not 0.9760000000000001); the change is below 1e-15 relative."""
    return float(f"{float(x):.15g}")


@dataclass
class ImportedCase:
    """`doc` (the case as a dict), `text` (TOML with comments), the data, power flow and the expected SEP."""

    doc: dict
    text: str
    data: PowerCase
    power_flow: PowerFlow
    emf_angles: np.ndarray   # (N,) power-flow angles of the unit EMFs, unit order of the case file (rad)
    coi_angles: np.ndarray   # the same relative to the centre of inertia: the SEP the model must have

    def system(self):
        from certroa.systems.case_file import from_dict

        return from_dict(self.doc, default_name=self.doc["name"])


def import_network(source, gfm, name: str | None = None, description: str | None = None,
                   d_over_m: float | None = None, evaluation: dict | None = None,
                   evaluation_notes: list[str] | None = None, command: str | None = None) -> ImportedCase:
    """Read `source` (see `read_network_data`) and `gfm` (see `read_gfm_table`), solve the power flow, and
    write the case.  `evaluation`: an optional `[evaluation]` table (window, samples, slices; `slices = "auto"`
    applies `certroa.systems.modes.weak_mode_slices`) with `evaluation_notes`, comment lines saying why; both
    add to (and override) the GFM table's own `[evaluation]`; `command`: the command line that wrote the file,
    for its header.  Raises `ModelError` if the reduced model's SEP does not reproduce the power flow to
    `SEP_TOL`."""
    data = read_network_data(source, name)
    table = read_gfm_table(gfm, d_over_m)
    pf = solve_power_flow(data)
    order = _unit_order(data, table)
    units, emf = _units(data, pf, table, order)
    M = np.array([2.0 * table.rows[int(data.gen_bus[g])].H for g in order])
    coi = emf - M @ emf / M.sum()
    doc = {"name": data.name, "description": description or table.description or f"{data.name}: {len(order)} GFM "
           f"units, {len(data.bus_ids)} buses (imported)", "system": {"kind": "network"}}
    blocks = [Block(None).add("name", doc["name"]).add("description", doc["description"]),
              Block("[system]").add("kind", "network")]
    blocks += _bus_blocks(data, pf, doc)
    blocks += [b for b, _ in units]
    doc["system"]["unit"] = [u for _, u in units]
    blocks += _line_blocks(data, doc)
    case = ImportedCase(doc, "", data, pf, emf, coi)
    system = case.system()
    err = float(np.max(np.abs(np.asarray(system.meta["sep_angles"]) - coi)))
    if not err < SEP_TOL:
        raise ModelError(f"{data.name}: the reduced model's SEP differs from the power flow by {err:.3g} rad; Newton "
                         "from zero angles found another equilibrium, or the power flow is not a stable point")
    ev = {**table.evaluation, **(evaluation or {})}
    if ev:
        blocks.append(_evaluation_block(system, ev, list(table.evaluation_notes) + list(evaluation_notes or []), doc))
    units_at = ", ".join(f"{k} = bus {u['bus']}" for k, u in enumerate(doc["system"]["unit"], 1))
    header = _header(data, table, pf) + [f"Units: {units_at}.", "Largest difference between the model's SEP and the "
                                         f"power-flow EMF angles (COI frame): {err:.1e} rad."]
    if command:
        header.insert(1, f"Command: {command}")
    case.text = render(header, blocks)
    return case


def _evaluation_block(system, ev: dict, notes: list[str], doc: dict) -> Block:
    from certroa.systems.modes import weak_mode_slices

    if ev.get("slices") == "auto":
        pairs, mode_notes = weak_mode_slices(system)
        ev["slices"] = [system.evaluation.slice_name(p) for p in pairs]
        notes = notes + ["Slices by the weak-mode rule (certroa.systems.modes.weak_mode_slices, fixed before any "
                         "result was measured): the units taking part most in the softest swing modes (weakest "
                         "synchronising torque), each in its angle-frequency plane (dd_i, nu_i), and the top two "
                         "units of each visited mode in their angle-angle plane. Participation factors of "
                         "Df(0):"] + mode_notes
    b = Block("[evaluation]", before=notes)
    for k, v in ev.items():
        b.add(k, v)
    doc["evaluation"] = ev
    return b


def _unit_order(data: PowerCase, table: GfmTable) -> list[int]:
    buses = [int(b) for b in data.gen_bus]
    missing = [b for b in buses if b not in table.rows]
    if missing:
        raise CaseError(f"{data.name}: the GFM table has no row for the generator(s) at bus(es) {missing}")
    extra = sorted(set(table.rows) - set(buses))
    if extra:
        raise CaseError(f"{data.name}: the GFM table names bus(es) {extra}, which hold no in-service generator")
    order = sorted(range(len(buses)), key=lambda g: buses[g])
    heaviest = max(order, key=lambda g: table.rows[buses[g]].H)  # first of equals, so the rule is deterministic
    return [g for g in order if g != heaviest] + [heaviest]


def _units(data, pf, table, order):
    index = {int(b): k for k, b in enumerate(data.bus_ids)}
    out, emf = [], []
    for g in order:
        bus = int(data.gen_bus[g])
        row = table.rows[bus]
        Vt, Sg = pf.V[index[bus]], pf.Sg[g]
        E = Vt + 1j * row.X_int * np.conj(Sg / Vt)
        emf.append(float(np.angle(E)))
        D = table.damping(row)
        u = {"bus": bus, "H": row.H, "D": _num(D), "E": _num(abs(E)), "P": _num(Sg.real), "X_int": row.X_int}
        slack = " (the power flow's reference bus)" if bus == pf.slack_bus else ""
        b = Block("[[system.unit]]", comment=f"generator row {int(data.gen_rows[g])} at bus {bus}{slack}"
                  + (f"; {row.note}" if row.note else ""))
        b.add("bus", bus, "terminal bus")
        b.add("H", row.H, "GFM table")
        b.add("D", u["D"], f"(D/M = {table.d_over_m}) x M, M = 2H" if table.d_over_m is not None else "GFM table")
        b.add("E", u["E"], f"|V_t + j X_int conj(S_g/V_t)|: V_t = {abs(Vt):.6f} at {np.degrees(np.angle(Vt)):.4f} deg, "
                           f"Q_g = {Sg.imag:.6f} (power flow)")
        b.add("P", u["P"], "P_g of the power flow" + (" (reference bus: balances the losses)" if slack else
                                                       f" (scheduled {data.Pg[g] * data.base_mva:g} MW)"))
        b.add("X_int", row.X_int, "GFM table")
        out.append((b, u))
    return out, np.array(emf)


def _bus_blocks(data, pf, doc):
    blocks, rows = [], []
    for k, bus in enumerate(data.bus_ids):
        t = {"id": int(bus)}
        b = Block("[[system.bus]]", comment=f"data bus {int(bus)}").add("id", int(bus))
        if data.Pd[k] or data.Qd[k]:
            t.update(P_load=_num(data.Pd[k]), Q_load=_num(data.Qd[k]), V_load=_num(abs(pf.V[k])))
            b.add("P_load", t["P_load"], f"PD = {data.Pd[k] * data.base_mva:g} MW")
            b.add("Q_load", t["Q_load"], f"QD = {data.Qd[k] * data.base_mva:g} MVAr")
            b.add("V_load", t["V_load"], "|V| of the power flow (constant impedance drawing PD, QD there)")
        if data.Gs[k] or data.Bs[k]:
            t.update(G_shunt=_num(data.Gs[k]), B_shunt=_num(data.Bs[k]))
            b.add("G_shunt", t["G_shunt"], f"GS = {data.Gs[k] * data.base_mva:g} MW at 1 p.u.")
            b.add("B_shunt", t["B_shunt"], f"BS = {data.Bs[k] * data.base_mva:g} MVAr at 1 p.u.")
        rows.append(t)
        blocks.append(b)
    doc["system"]["bus"] = rows
    return blocks


def _line_blocks(data, doc):
    blocks, rows = [], []
    for br in data.branches:
        kind = "transformer" if (br.tap != 1.0 or br.shift != 0.0) else "line"
        t = {"from": br.src, "to": br.dst, "R": _num(br.R), "X": _num(br.X)}
        b = Block("[[system.line]]", comment=f"branch row {br.row} ({kind})")
        b.add("from", br.src).add("to", br.dst).add("R", t["R"], "BR_R").add("X", t["X"], "BR_X")
        if br.B:
            t["B_half"] = _num(br.B / 2)
            b.add("B_half", t["B_half"], f"BR_B / 2 (BR_B = {br.B:g})")
        if br.tap != 1.0:
            t["tap"] = _num(br.tap)
            b.add("tap", t["tap"], "TAP")
        if br.shift != 0.0:
            t["shift"] = _num(br.shift)
            b.add("shift", t["shift"], "SHIFT (degrees)")
        rows.append(t)
        blocks.append(b)
    doc["system"]["line"] = rows
    return blocks


def _header(data: PowerCase, table: GfmTable, pf: PowerFlow) -> list[str]:
    from certroa.version import __version__

    lines = [f"{data.name}: certroa network case written by `certroa import` (certroa {__version__}, "
             f"{date.today().isoformat()}).",
             f"Network data: {data.source}; {len(data.bus_ids)} buses, {len(data.branches)} branches, "
             f"{len(data.gen_bus)} generators in service; per unit on {data.base_mva:g} MVA.",
             f"GFM parameters: {table.source or 'GFM table'}.",
             "Damping: " + (f"uniform D/M = {table.d_over_m} 1/s (the COI-reduced model needs a uniform ratio)"
                            + (f"; {table.reason}" if table.reason else "") if table.d_over_m is not None
                            else "per generator from the GFM table (ratio D/M uniform, checked when loaded)") + ".",
             f"Operating point: Newton-Raphson AC power flow (certroa.interop.power_flow), flat start, "
             f"{pf.iterations} iterations, largest mismatch {pf.mismatch:.1e} p.u.; reference bus {pf.slack_bus}; "
             "generator Q limits not enforced.",
             "Each generator is a GFM unit: EMF E behind X_int at its bus, E = |V_t + j X_int conj(S_g / V_t)|, "
             "P = P_g (the power-flow output), so the reduced model's SEP is the power-flow point.",
             "Loads: constant impedances drawing PD + j QD at the power-flow voltage V_load (not at 1 p.u.), "
             "so that the Kron-reduced network reproduces the power-flow currents.",
             "Unit order: by bus id, except that the unit of largest inertia is last (the COI constraints "
             "eliminate the last unit, and the heaviest one moves least)."]
    return lines
