"""The `[system]` table of a `kind = "network"` case file: units, optional buses, lines (schema in README.md).

Without `[[system.bus]]` tables every unit is its own bus and lines join unit numbers (the paper's cases).
With them, lines join bus ids, every unit names its terminal `bus` and its internal reactance `X_int`, and
the load buses are Kron-reduced away (`certroa/systems/kron.py`, docs/networks.md).
"""

from __future__ import annotations

from certroa.errors import CaseError
from certroa.systems.kron import Bus
from certroa.systems.network import Line, Unit

SYSTEM_KEYS = {"kind", "unit", "line", "bus"}
UNIT_KEYS = {"H", "D", "E", "P", "G_shunt", "B_shunt", "bus", "X_int"}
LINE_KEYS = {"from", "to", "R", "X", "B_half", "tap", "shift"}
BUS_KEYS = {"id", "P_load", "Q_load", "V_load", "G_shunt", "B_shunt"}


def _integer(table: dict, key: str, where: str) -> int:
    v = table.get(key)
    if isinstance(v, bool) or not isinstance(v, int):
        raise CaseError(f"{where}: {key!r} must be an integer, got {v!r}")
    return v


def parse_network(s: dict, name: str) -> tuple[list[Unit], list[Line], list[Bus] | None]:
    """Units, lines and buses (None without `[[system.bus]]`) of a network `[system]` table, keys validated."""
    from certroa.systems.case_file import check_keys, number  # case_file imports this module

    check_keys(s, SYSTEM_KEYS, f"{name}: [system]")
    units_t, lines_t, buses_t = s.get("unit", []), s.get("line", []), s.get("bus")
    if not all(isinstance(t, list) for t in (units_t, lines_t, buses_t or [])):
        raise CaseError(f"{name}: use [[system.unit]], [[system.line]] and [[system.bus]] arrays of tables")
    buses = None
    if buses_t is not None:
        buses = []
        for k, b in enumerate(buses_t, 1):
            where = f"{name}: bus table {k}"
            check_keys(b, BUS_KEYS, where)
            buses.append(Bus(_integer(b, "id", where), *(number(b, key, where, False, default)
                                                           for key, default in (("P_load", 0.0), ("Q_load", 0.0),
                                                                                ("V_load", 1.0), ("G_shunt", 0.0),
                                                                                ("B_shunt", 0.0)))))
    units = []
    for k, u in enumerate(units_t, 1):
        where = f"{name}: unit {k}"
        check_keys(u, UNIT_KEYS, where)
        units.append(Unit(*(number(u, key, where) for key in ("H", "D", "E", "P")),
                          G_shunt=number(u, "G_shunt", where, False), B_shunt=number(u, "B_shunt", where, False),
                          bus=_integer(u, "bus", where) if "bus" in u else None,
                          X_int=number(u, "X_int", where, False)))
    lines = []
    for k, ln in enumerate(lines_t, 1):
        where = f"{name}: line {k}"
        check_keys(ln, LINE_KEYS, where)
        ends = [ln.get("from"), ln.get("to")]
        if not all(isinstance(e, int) and not isinstance(e, bool) for e in ends):
            what = "unit numbers (from 1)" if buses is None else "bus ids"
            raise CaseError(f"{where}: 'from' and 'to' must be integer {what}")
        lines.append(Line(ends[0], ends[1], number(ln, "R", where), number(ln, "X", where),
                          number(ln, "B_half", where, False), number(ln, "tap", where, False, 1.0),
                          number(ln, "shift", where, False)))
    return units, lines, buses
