"""`certroa info CASE`: model summary, SEP, linearisation and rigorous bounds on the evaluation window."""

from __future__ import annotations

import numpy as np

from certroa.evaluation.plots import axis_labels
from certroa.systems import load_case
from certroa.systems.bounds import bounds_ball, bounds_window


def register(sub) -> None:
    from certroa.commands import add_command

    p = add_command(
        sub, "info", "print a case's model: states, SEP, linearisation, rigorous bounds; --settings",
        "Print what certroa built from a case file: the state vector with names and units, the stable "
        "equilibrium (SEP), the eigenvalues of the linearisation and rigorous interval bounds of f and its "
        "derivatives on the evaluation window. With --settings, print every stage's settings in force for this "
        "case (the case file's tables over the defaults) as TOML you can copy into the file.",
        [("certroa info case2", "model summary of Case II"),
         ("certroa info mygrid.toml --settings", "the settings in force for your case, defaults marked")])
    p.add_argument("case", help="case name (`certroa cases`) or path to a TOML case file")
    p.add_argument("--window", type=float, default=None, help="half-width of the bound box (default: the case's "
                   "[evaluation] window)")
    p.add_argument("--settings", action="store_true", help="print the settings in force (every table) and exit")
    p.set_defaults(func=run)


def run(args) -> int:
    s = load_case(args.case)
    if args.settings:
        print(f"# settings in force for {s.name} (case file over the defaults; `certroa run --show-settings` "
              "adds the run's flags)")
        print(s.settings.describe(), end="")
        return 0
    w = s.evaluation.window if args.window is None else args.window
    print(f"case      {s.name}  ({s.meta.get('kind')})")
    print(f"n         {s.n}   states: {', '.join(axis_labels(s.state_names, s.state_units))}")
    sep = np.asarray(s.meta.get("sep_angles", []))
    if sep.size:
        print(f"SEP       {s.meta['sep_label']}: {np.array2string(sep, precision=6)}")
        print(f"          in degrees: {np.array2string(np.degrees(sep), precision=4)}")
    ev = s.eigenvalues
    ev = ev[np.lexsort((ev.imag, ev.real))]
    print("eigenvalues of Df(0):")
    for lam in ev:
        print(f"          {lam.real:+.8f} {lam.imag:+.8f}j")
    print(f"slowest decay rate {s.slowest_decay_rate:.6g} 1/s")
    b = bounds_window(s, w)
    print(f"rigorous bounds on the window [-{w}, {w}]^{s.n} (interval arithmetic, not sampled):")
    print(f"          sup||f||_2 <= {b.f:.6g}   sup||Df||_2 <= {b.df:.6g}   sup||D2f|| <= {b.d2f:.6g}")
    bb = bounds_ball(s, 0.5)
    print(f"on the ball ||x||_2 <= 0.5: sup||f||_2 <= {bb.f:.6g}   sup||Df||_2 <= {bb.df:.6g}   "
          f"sup||D2f|| <= {bb.d2f:.6g}")
    return 0
