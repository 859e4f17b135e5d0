"""Commented case-file templates, one per model kind (`certroa init NAME --kind smib|network|generic`).

Each template is a complete case that loads and validates as written (a stable equilibrium at the origin); every
key is explained beside it, and the optional stage tables are shown commented out with their defaults
(`certroa info CASE --settings` prints the values in force).
"""

from __future__ import annotations

from certroa.errors import CaseError
from certroa.settings import CaseSettings

KINDS = ("smib", "network", "generic")

_HEAD = """\
# {name}: a certroa case file (TOML). Check it with `certroa validate {file}`, print the model with
# `certroa info {file}` and the settings in force with `certroa info {file} --settings`;
# run every method with `certroa run {file} --truth` (add --smoke for a quick look).
name = "{name}"
description = "{description}"
"""

_SMIB = """
[system]                 # one GFM unit against an infinite bus, in SEP-shifted coordinates:
kind = "smib"            #   x1' = x2,  x2' = (Pm - Pmax sin(x1 + delta_s) - D x2) / M,  delta_s = asin(Pm / Pmax)
M = 1.0                  # inertia constant (s), M = 2H
D = 0.1                  # damping (p.u.); > 0 for an asymptotically stable equilibrium
Pm = 2.0                 # active-power setpoint (p.u.)
Pmax = 2.5               # peak transferable power E V / X (p.u.), must exceed |Pm|
"""

_NETWORK = """
[system]                 # N GFM units (VSM swing dynamics) on a line network, reduced to the COI frame:
kind = "network"         #   state x = [dd_1..dd_(N-1), nu_1..nu_(N-1)], n = 2 (N - 1)

[[system.unit]]          # units are numbered 1, 2, ... in file order
H = 5.0                  # inertia time constant (s); M = 2H
D = 1.0                  # damping (p.u.); D/M must be equal for all units (the COI frame needs it)
E = 1.03                 # terminal-voltage magnitude (p.u.)
P = 0.6                  # active-power setpoint (p.u.)
# G_shunt = 0.0          # optional shunt admittance at the unit's bus (p.u.)
# B_shunt = 0.0

[[system.unit]]
H = 4.0
D = 0.8
E = 1.02
P = 0.4

[[system.unit]]
H = 3.0
D = 0.6
E = 1.01
P = 0.5

[[system.line]]
from = 1                 # unit numbers (or bus ids when the file has [[system.bus]] tables)
to = 2
R = 0.05                 # series resistance (p.u.)
X = 0.4                  # series reactance (p.u.)
# B_half = 0.0           # optional half line-charging susceptance (pi model)

[[system.line]]
from = 2
to = 3
R = 0.05
X = 0.5

[[system.line]]
from = 1
to = 3
R = 0.06
X = 0.6
"""

_GENERIC = """
[system]                 # any vector field x' = f(x) with a stable equilibrium at the origin
kind = "generic"
equations = ["x2", "-a*sin(x1) - c*x2"]   # one formula per state, in x1..xn: + - * / **, sin cos tan exp log
                                         # sqrt tanh atan fabs, pi, and the parameters below
params = { a = 1.0, c = 0.5 }
state_names = ["theta", "omega"]         # optional: names and units on figures and tables
state_units = ["rad", "rad/s"]
"""

_TAIL = """
[evaluation]             # where every method is measured (optional)
window = {window}             # half-width w: 2-D slices [-w, w]^2 through the SEP, the box [-w, w]^n
samples = 100000         # Monte-Carlo samples per slice
slices = "all"           # or a list such as ["x1,x2", "x1,x3"]

# Optional stage settings (defaults shown; `certroa info {file} --settings` prints them all):
{stages}"""

#: (table, key, what it means) of the stage settings the template shows, commented out, with their defaults
_STAGE_KEYS = (("expansion", "budget", "oracle queries of the probabilistic expansion"),
               ("neural", "R", "half-width of the neural certificate's verification box"),
               ("certificate", "max_cells", "verifier cells per call (a budget in cells, never seconds)"),
               ("pipeline", "truth_grid", "ground-truth grid points per axis (certroa run --truth)"))


def _stages() -> str:
    defaults = CaseSettings()
    lines = []
    for table, key, what in _STAGE_KEYS:
        lines += [f"# [{table}]", f"# {f'{key} = {getattr(getattr(defaults, table), key)!r}':<22} # {what}"]
    return "\n".join(lines) + "\n"

_DESCRIPTION = {"smib": "one GFM unit against an infinite bus", "network": "three GFM units on a meshed network",
                "generic": "a damped pendulum written as equations"}
_WINDOW = {"smib": 1.0, "network": 0.8, "generic": 1.0}


def case_template(name: str, kind: str = "network", file: str | None = None) -> str:
    """The commented TOML text of a new case `name` of model `kind` (`KINDS`); `file` is the path quoted in the
    comments (default `NAME.toml`)."""
    if kind not in KINDS:
        raise CaseError(f"unknown kind {kind!r}: use one of {list(KINDS)}")
    if not name or any(c in name for c in '"\\\n'):
        raise CaseError(f"case name {name!r}: give a plain name (letters, digits, -, _)")
    file = file or f"{name}.toml"
    body = {"smib": _SMIB, "network": _NETWORK, "generic": _GENERIC}[kind]
    return (_HEAD.format(name=name, file=file, description=_DESCRIPTION[kind]) + body
            + _TAIL.format(window=_WINDOW[kind], file=file, stages=_stages()))
