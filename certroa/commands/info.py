"""`certroa info CASE`: model summary, SEP, linearisation and rigorous bounds on the evaluation window."""

from __future__ import annotations

import numpy as np

from certroa.systems import load_case
from certroa.systems.bounds import bounds_ball, bounds_window


def register(sub) -> None:
    p = sub.add_parser("info", help="print n, the SEP, the linearisation and rigorous bounds of a case")
    p.add_argument("case", help="case name (case1, case2, case3) or path to a TOML case file")
    p.add_argument("--window", type=float, default=None, help="half-width of the bound box (default: the case's)")
    p.set_defaults(func=run)


def run(args) -> int:
    s = load_case(args.case)
    w = s.evaluation.window if args.window is None else args.window
    print(f"case      {s.name}  ({s.meta.get('kind')})")
    print(f"n         {s.n}   states: {', '.join(s.state_names)}")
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
