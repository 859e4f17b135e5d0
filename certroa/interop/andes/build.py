"""Build an ANDES `System` holding `copies` disconnected copies of a certroa case (one trajectory per copy).

Batching copies in one system lets one ANDES time step advance many trajectories: ANDES evaluates each model
vectorised over its devices, so the per-step Python overhead (about 1.5 ms) is paid once per batch.

Per copy: one `Bus` per unit (plus the infinite bus of a SMIB case), `Line`s with R, X and `b = 2 B_half`,
`Shunt`s for unit shunts, a `PV` per unit and one `Slack` (the last unit's bus, or the infinite bus), and a
dynamic unit per `PV`/`Slack` of a unit: `GENCLS` (`unit="GENCLS"`) or the `REGCV1` virtual synchronous
generator (`unit="REGCV1"`).  The power flow's injections are the units' electrical powers at certroa's SEP,
so the power flow lands on the SEP; the setpoints are then overwritten with the case's `P` (and `E`).
"""

from __future__ import annotations

import logging
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from certroa.errors import ConfigError, DependencyError, ModelError
from certroa.interop.andes.mapping import GridData, SwingScale

UNITS = ("GENCLS", "REGCV1")
VN = 110.0  # every bus on one voltage level and one MVA base (100), so no per-unit conversion happens
XD1 = 1e-8  # GENCLS internal reactance (p.u.): see the package docstring for why it is negligible


def import_andes():
    """The `andes` module, or a `DependencyError` saying how to install it."""
    try:
        import andes
    except ImportError as exc:
        raise DependencyError("the ANDES bridge needs the optional dependency ANDES (>= 2.0, Python >= 3.11): "
                              "pip install 'certroa[andes]'") from exc
    return andes


@contextmanager
def quiet():
    """ANDES logs every run at INFO and warns on our tighter tolerances; keep its logger at ERROR meanwhile."""
    log = logging.getLogger("andes")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(level)


@contextmanager
def codegen_lock():
    """Serialise ANDES system construction across processes: on first use ANDES generates its model code into
    `~/.andes/pycode` (about 15 s CPU) without a lock, and parallel oracle workers or test workers would race."""
    try:
        import fcntl
    except ImportError:  # no POSIX locks (Windows): run unguarded
        yield
        return
    with open(Path(tempfile.gettempdir()) / "certroa-andes-codegen.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def build_system(grid: GridData, copies: int, unit: str, scale: SwingScale, converter: dict | None = None):
    """ANDES `System` with `copies` copies of `grid`, set up and initialised for TDS at the SEP.

    Args:
        grid: the case (`mapping.grid_data`).
        copies: number of independent copies.
        unit: "GENCLS" or "REGCV1".
        scale: the swing mapping (fn).
        converter: `REGCV1` parameters other than M, D (e.g. `{"xs": 0.15, "Kpvd": 1.0}`); ANDES defaults else.

    Returns:
        The ANDES `System` after power flow and `TDS.init()`, with `tm0` (GENCLS) or `Pref` (REGCV1) set to
        the case's `P` and the GENCLS EMF to the case's `E`.
    """
    if unit not in UNITS:
        raise ConfigError(f"unit must be one of {UNITS}, got {unit!r}")
    if converter and unit != "REGCV1":
        raise ConfigError("converter parameters apply to unit='REGCV1' only")
    andes = import_andes()
    with quiet():
        with codegen_lock():
            ss = andes.System(no_output=True, default_config=True)
            nb, N = grid.n_buses, grid.N
            for c in range(copies):
                _add_copy(ss, grid, c, nb, N, unit, scale, converter or {})
            ss.setup()
        ss.PFlow.config.tol = 1e-12
        ss.PFlow.run()
        if not ss.PFlow.converged:
            raise ModelError("ANDES' power flow at certroa's SEP did not converge")
        tds = ss.TDS
        tds.config.no_tqdm = 1
        tds.config.criteria = 0  # no angle-separation stop: certroa's label rule decides
        tds.init()
    dyn = getattr(ss, unit)
    if unit == "GENCLS":
        dyn.tm0.v[:] = np.tile(grid.P, copies)
        dyn.vf0.v[:] = np.tile(grid.E, copies)
    else:
        dyn.Pref.v[:] = np.tile(grid.P, copies)
    for mdl in ss.exist.pflow_tds.values():
        if mdl.n > 0:
            mdl.snapshot_init()  # reinit() restores these setpoints, not the power flow's
    want = np.tile(grid.sep, copies)
    got = np.asarray(dyn.delta.v, float)
    if not np.allclose(got, want, atol=1e-5):
        raise ModelError(f"ANDES initialised the units at angles {got[:N]} instead of the SEP {grid.sep}")
    return ss


def _add_copy(ss, grid: GridData, c: int, nb: int, N: int, unit: str, scale: SwingScale, converter: dict):
    bus = lambda b: c * nb + b + 1  # noqa: E731
    D = scale.andes_damping(grid.D)
    for b in range(nb):
        v0 = grid.E[b] if b < N else grid.v_inf
        a0 = grid.sep[b] if b < N else 0.0
        ss.add("Bus", dict(idx=bus(b), name=f"c{c}b{b + 1}", Vn=VN, v0=v0, a0=a0))
    for k, (i, j, R, X, Bh) in enumerate(grid.lines):
        ss.add("Line", dict(idx=f"c{c}L{k}", bus1=bus(i), bus2=bus(j), r=R, x=X, b=2.0 * Bh, Vn1=VN, Vn2=VN))
    for i in range(N):
        if grid.G_shunt[i] or grid.B_shunt[i]:
            ss.add("Shunt", dict(idx=f"c{c}S{i}", bus=bus(i), g=grid.G_shunt[i], b=grid.B_shunt[i], Vn=VN))
    slack_unit = N - 1 if grid.kind == "network" else None
    for i in range(N):
        gen = dict(idx=f"c{c}g{i}", bus=bus(i), Vn=VN, p0=grid.Pe_sep[i], v0=grid.E[i], pmax=999, pmin=-999)
        if i == slack_unit:
            ss.add("Slack", {**gen, "a0": grid.sep[i]})
        else:
            ss.add("PV", gen)
    if grid.kind == "smib":
        ss.add("Slack", dict(idx=f"c{c}inf", bus=bus(N), Vn=VN, v0=grid.v_inf, a0=0.0, pmax=999, pmin=-999))
    for i in range(N):
        common = dict(idx=f"c{c}u{i}", bus=bus(i), gen=f"c{c}g{i}", Sn=100.0, fn=scale.fn, M=2 * grid.H[i], D=D[i])
        if unit == "GENCLS":
            ss.add("GENCLS", {**common, "Vn": VN, "xd1": XD1, "ra": 0.0})
        else:
            ss.add("REGCV1", {**common, "kw": 0.0, "kv": 0.0, **converter})
