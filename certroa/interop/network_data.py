"""Standard power-flow data in: MATPOWER `.m` files, PYPOWER case dicts and pandapower nets, as one `PowerCase`.

All three are read into MATPOWER's matrices (bus, gen, branch; MW / MVAr on `baseMVA`, impedances in p.u.) and
then to per-unit arrays of in-service elements.  MATPOWER files go through `matpowercaseframes`, pandapower
nets through pandapower's own `to_ppc` converter; both are imported lazily (`pip install certroa[network]`).

Column indices are MATPOWER's (caseformat): bus `BUS_I 0, BUS_TYPE 1, PD 2, QD 3, GS 4, BS 5, VM 7, VA 8`;
gen `GEN_BUS 0, PG 1, QG 2, VG 5, GEN_STATUS 7`; branch `F_BUS 0, T_BUS 1, BR_R 2, BR_X 3, BR_B 4, TAP 8,
SHIFT 9, BR_STATUS 10`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from certroa.errors import CaseError

EXTRA = "pip install 'certroa[network]'"


def _missing(package: str, purpose: str) -> CaseError:
    return CaseError(f"{purpose} needs the optional package {package!r}: {EXTRA}")


def pandapower(purpose: str):
    """The optional `pandapower` package (plain lazy import), or `CaseError` naming the extra."""
    try:
        import pandapower as pp
        import pandapower.networks  # noqa: F401  (pp.networks)
    except ImportError:
        raise _missing("pandapower", purpose) from None
    return pp


def matpowercaseframes(purpose: str):
    """The optional `matpowercaseframes` package, or `CaseError` naming the extra."""
    try:
        import matpowercaseframes as mcf
    except ImportError:
        raise _missing("matpowercaseframes", purpose) from None
    return mcf


@dataclass(frozen=True)
class Branch:
    """A line or transformer between bus ids `src`, `dst` (pi model, p.u.); `row`: its 1-based data row."""

    src: int
    dst: int
    R: float
    X: float
    B: float          # total line charging (B_half = B / 2 at each end)
    tap: float        # off-nominal ratio at `src` (MATPOWER TAP, 0 read as 1)
    shift: float      # degrees
    row: int


@dataclass(frozen=True)
class PowerCase:
    """In-service power-flow data in per unit on `base_mva` (arrays of shape `(B,)` per bus, `(G,)` per gen).

    Attributes:
        bus_ids: bus numbers (positive; MATPOWER's own, or pandapower's bus index + 1).
        bus_type: 1 PQ, 2 PV, 3 reference.
        Pd, Qd: load demand; Gs, Bs: shunt admittance (p.u. at 1 p.u. voltage).
        gen_bus, Pg, Qg, Vg, gen_rows: generator bus id, scheduled output (Qg counts only at a PQ bus), voltage
            setpoint, 1-based data row.
        source: where the data came from, in words (written into the case file).
    """

    name: str
    source: str
    base_mva: float
    bus_ids: np.ndarray
    bus_type: np.ndarray
    Pd: np.ndarray
    Qd: np.ndarray
    Gs: np.ndarray
    Bs: np.ndarray
    gen_bus: np.ndarray
    Pg: np.ndarray
    Qg: np.ndarray
    Vg: np.ndarray
    gen_rows: np.ndarray
    branches: tuple[Branch, ...]


def read_network_data(source, name: str | None = None) -> PowerCase:
    """`source`: a `.m` path (MATPOWER), a pandapower `.json` path, a PYPOWER dict (`baseMVA`, `bus`, `gen`,
    `branch`), a pandapower net, or `"pandapower:case39"` (any network function of `pandapower.networks`)."""
    if type(source).__name__ == "pandapowerNet":  # a dict subclass: test it first
        return from_pandapower(source, name or str(getattr(source, "name", "") or "pandapower_net"), "pandapower net")
    if isinstance(source, dict):
        return from_ppc(source, name or "case", "PYPOWER case dict")
    if isinstance(source, (str, Path)) and str(source).startswith("pandapower:"):
        fn = str(source).split(":", 1)[1]
        pn = pandapower("reading a pandapower network").networks
        if not hasattr(pn, fn):
            raise CaseError(f"pandapower.networks has no network {fn!r}")
        return from_pandapower(getattr(pn, fn)(), name or fn, f"pandapower.networks.{fn}()")
    if isinstance(source, (str, Path)):
        p = Path(source)
        if p.suffix not in (".m", ".json"):
            raise CaseError(f"{p}: give a MATPOWER .m file, a pandapower .json file, a PYPOWER dict, a pandapower "
                            "net or 'pandapower:NAME'")
        if not p.exists():
            raise CaseError(f"{p}: no such file")
        if p.suffix == ".json":
            pp = pandapower("reading a pandapower .json file")
            return from_pandapower(pp.from_json(str(p)), name or p.stem, f"pandapower file {p.name}")
        mcf = matpowercaseframes("reading a MATPOWER .m file")
        cf = mcf.CaseFrames(str(p))
        ppc = {"baseMVA": float(cf.baseMVA), "bus": cf.bus.to_numpy(float), "gen": cf.gen.to_numpy(float),
               "branch": cf.branch.to_numpy(float)}
        return from_ppc(ppc, name or p.stem, f"MATPOWER file {p.name} (read with matpowercaseframes)")
    raise CaseError(f"cannot read network data from a {type(source).__name__}")


def from_pandapower(net, name: str, source: str) -> PowerCase:
    """Through pandapower's `to_ppc` (its own MATPOWER export; bus numbers there are pandapower's bus index)."""
    pandapower("reading a pandapower net")
    from pandapower.converter.pypower import to_ppc

    ppc = to_ppc(net, init="flat")
    pp_version = pandapower("reading a pandapower net").__version__
    return from_ppc(ppc, name, f"{source}, pandapower {pp_version}, exported with its to_ppc; bus id = pandapower "
                               "bus index + 1")


def from_ppc(ppc: dict, name: str, source: str) -> PowerCase:
    """Per-unit, in-service arrays from MATPOWER matrices (one `Branch` per data row, parallel ones kept)."""
    try:
        base = float(ppc["baseMVA"])
        bus, gen, br = (np.atleast_2d(np.asarray(ppc[k], dtype=float)) for k in ("bus", "gen", "branch"))
    except (KeyError, TypeError, ValueError) as exc:
        raise CaseError(f"{name}: not a MATPOWER/PYPOWER case ({exc}); it needs baseMVA, bus, gen, branch") from None
    ids = bus[:, 0].astype(int)
    shift_ids = 1 if ids.min() < 1 else 0  # PYPOWER/pandapower number buses from 0; certroa ids start at 1
    ids = ids + shift_ids
    live = bus[:, 1] != 4
    on_gen = gen[:, 7] > 0 if gen.shape[1] > 7 else np.ones(len(gen), bool)
    on_br = br[:, 10] > 0 if br.shape[1] > 10 else np.ones(len(br), bool)
    live_ids = set(ids[live].tolist())
    rows = []
    for k in np.flatnonzero(on_br):
        f, t = int(br[k, 0]) + shift_ids, int(br[k, 1]) + shift_ids
        if f in live_ids and t in live_ids:
            if br[k, 2] == 0 and br[k, 3] == 0:
                raise CaseError(f"{name}: branch row {k + 1} ({f}-{t}) has zero impedance; merge the two buses in the "
                                "source data (certroa needs an impedance to Kron-reduce)")
            tap = br[k, 8] if br.shape[1] > 8 and br[k, 8] != 0 else 1.0
            shift = br[k, 9] if br.shape[1] > 9 else 0.0
            rows.append(Branch(f, t, br[k, 2], br[k, 3], br[k, 4], float(tap), float(shift), int(k) + 1))
    g = np.flatnonzero(on_gen & np.isin(gen[:, 0].astype(int) + shift_ids, list(live_ids)))
    return PowerCase(name=name, source=source, base_mva=base, bus_ids=ids[live], bus_type=bus[live, 1].astype(int),
                     Pd=bus[live, 2] / base, Qd=bus[live, 3] / base, Gs=bus[live, 4] / base, Bs=bus[live, 5] / base,
                     gen_bus=gen[g, 0].astype(int) + shift_ids, Pg=gen[g, 1] / base, Qg=gen[g, 2] / base,
                     Vg=gen[g, 5].copy(),
                     gen_rows=g + 1, branches=tuple(rows))
