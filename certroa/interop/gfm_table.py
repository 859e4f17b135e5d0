"""The GFM parameters of each generator that standard power-flow data lack: inertia, damping, internal reactance.

A TOML table (or a CSV file with the columns `bus, H, X_int[, D][, note]`, `#` comment lines allowed)::

    source = "H and X'd: Pai (1989), New England system, 100 MVA base"
    D_over_M = 0.1                  # uniform damping-to-inertia ratio (1/s): D = D_over_M * 2 H
    D_over_M_reason = "..."         # optional, copied into the case file
    [[generator]]
    bus = 30                        # the generator's bus id in the network data
    H = 42.0                        # inertia time constant (s) on the case base; M = 2 H
    X_int = 0.031                   # internal reactance EMF node -> terminal bus (p.u. on the case base)
    # D = 8.4                       # per-generator damping instead of D_over_M (the ratio must still be uniform)
    [evaluation]                    # optional: the case file's [evaluation] table, with the reasons for it
    window = 0.8
    slices = "auto"                 # the weak-mode rule (certroa.systems.modes), or "all", or ["x1,x2", ...]
    notes = ["why this window ..."] # comment lines written above [evaluation]

E and P are not in the table: the power flow gives them (`import_network`).
"""

from __future__ import annotations

import csv
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

from certroa.errors import CaseError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_TOP = {"source", "description", "D_over_M", "D_over_M_reason", "generator", "evaluation"}
_EVAL = {"window", "samples", "slices", "notes"}
_ROW = {"bus", "H", "X_int", "D", "note"}


@dataclass(frozen=True)
class GfmRow:
    bus: int
    H: float
    X_int: float
    D: float | None = None
    note: str = ""


@dataclass(frozen=True)
class GfmTable:
    """Rows keyed by generator bus id; `d_over_m` (or per-row `D`); `source`, `reason`: words for the case file;
    `evaluation` (window, samples, slices) and `evaluation_notes` for its `[evaluation]` table."""

    rows: dict[int, GfmRow]
    d_over_m: float | None
    source: str
    reason: str = ""
    description: str = ""
    evaluation: dict = field(default_factory=dict)
    evaluation_notes: tuple[str, ...] = ()

    def damping(self, row: GfmRow) -> float:
        """`D` of a generator: the uniform ratio times `M = 2H`, or the row's own `D`."""
        return self.d_over_m * 2.0 * row.H if self.d_over_m is not None else row.D


def read_gfm_table(source, d_over_m: float | None = None) -> GfmTable:
    """From a `.toml` / `.csv` path or a dict of the TOML layout; `d_over_m` overrides the table's ratio."""
    if isinstance(source, GfmTable):
        doc, where = None, "GFM table"
        table = source
    elif isinstance(source, dict):
        doc, where = source, "GFM table"
    else:
        p = Path(source)
        where = str(p)
        if not p.exists():
            raise CaseError(f"{p}: no such GFM parameter table")
        if p.suffix == ".csv":
            doc = {"source": f"GFM table {p.name}", "generator": _csv_rows(p)}
        else:
            try:
                doc = tomllib.loads(p.read_text())
            except tomllib.TOMLDecodeError as exc:
                raise CaseError(f"{p}: malformed TOML: {exc}") from None
            doc.setdefault("source", f"GFM table {p.name}")
    if doc is not None:
        table = _from_doc(doc, where)
    if d_over_m is not None:
        table = replace(table, d_over_m=float(d_over_m), reason="given on the command line")
    if table.d_over_m is None and any(r.D is None for r in table.rows.values()):
        raise CaseError(f"{where}: give D_over_M (uniform ratio) or a D for every generator")
    if table.d_over_m is not None and not table.d_over_m >= 0:
        raise CaseError(f"{where}: D_over_M must be non-negative, got {table.d_over_m}")
    return table


def _csv_rows(path: Path) -> list[dict]:
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    rows = []
    for r in csv.DictReader(lines):
        row = {}
        for k, v in r.items():
            k, v = (k or "").strip(), (v or "").strip()
            if not v:
                continue
            try:
                row[k] = v if k == "note" else (int(v) if k == "bus" else float(v))
            except ValueError:
                raise CaseError(f"{path}: column {k!r} must be a number, got {v!r}") from None
        rows.append(row)
    return rows


def _from_doc(doc: dict, where: str) -> GfmTable:
    unknown = set(doc) - _TOP
    if unknown:
        raise CaseError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(_TOP)}")
    rows: dict[int, GfmRow] = {}
    for k, r in enumerate(doc.get("generator", []), 1):
        if not isinstance(r, dict) or set(r) - _ROW:
            raise CaseError(f"{where}: generator {k} must be a table with keys among {sorted(_ROW)}")
        missing = {"bus", "H", "X_int"} - set(r)
        if missing:
            raise CaseError(f"{where}: generator {k} lacks {sorted(missing)}")
        bus = r["bus"]
        if isinstance(bus, bool) or not isinstance(bus, int):
            raise CaseError(f"{where}: generator {k}: bus must be an integer bus id, got {bus!r}")
        if bus in rows:
            raise CaseError(f"{where}: two rows for the generator at bus {bus}")
        try:
            rows[bus] = GfmRow(bus, float(r["H"]), float(r["X_int"]), None if "D" not in r else float(r["D"]),
                               str(r.get("note", "")))
        except (TypeError, ValueError):
            raise CaseError(f"{where}: generator {k}: H, X_int and D must be numbers") from None
    if not rows:
        raise CaseError(f"{where}: no [[generator]] rows")
    ev = dict(doc.get("evaluation", {}))
    if set(ev) - _EVAL:
        raise CaseError(f"{where}: [evaluation] keys must be among {sorted(_EVAL)}, got {sorted(ev)}")
    notes = ev.pop("notes", [])
    if isinstance(notes, str):
        notes = [notes]
    dm = doc.get("D_over_M")
    return GfmTable(rows, None if dm is None else float(dm), str(doc.get("source", "")),
                    str(doc.get("D_over_M_reason", "")), str(doc.get("description", "")), ev,
                    tuple(str(n) for n in notes))
