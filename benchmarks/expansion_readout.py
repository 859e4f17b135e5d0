"""Re-read a saved LCB readout at other levels `(beta, gamma)` (same posterior, same core) and measure it on a run's
truth slices and a box truth set: coverage of the truth / false inclusion (% of the window) per slice and in the box.

    python benchmarks/expansion_readout.py case2 /tmp/s5c2 READOUT.npz BOX.npz 3,0.1 2,0.05

The levels also steer the frontier acquisition during a run, so a re-read is not a run with those levels
(benchmarks/results/expansion.md, session 8, says which rows are which).
"""

import glob
import sys
import time

import numpy as np
import torch

import certroa
from certroa.active.readout import LCBReadout
from certroa.regions import load_region


def truth_sets(system, run: str, box: str) -> list:
    """`[(name, X, labels)]`: every slice lattice of `run/truth`, then the box set."""
    sets = []
    for fn in sorted(glob.glob(f"{run}/truth/slice_*.npz")):
        d = np.load(fn)
        a, b = d["pair"]
        ax = d["axis"]
        G = np.stack(np.meshgrid(ax, ax, indexing="ij"), -1).reshape(-1, 2)
        P = np.zeros((len(G), system.n))
        P[:, [a, b]] = G
        sets.append((f"x{a + 1},x{b + 1}", P, d["labels"].reshape(-1)))
    d = np.load(box)
    sets.append(("box", d["X"], d["labels"]))
    return sets


def main() -> None:
    torch.set_num_threads(1)
    case, run, path, box = sys.argv[1:5]
    system = certroa.load_case(case)
    R = load_region(path)
    sets = truth_sets(system, run, box)
    for arg in sys.argv[5:] or [f"{R.beta},{R.gamma}"]:
        beta, gamma = map(float, arg.split(","))
        Rd = LCBReadout(R.posterior, R.core, R.half_width, beta, gamma, R.max_depth)
        t0, parts, worst = time.process_time(), [], 0.0
        for name, X, lab in sets:
            inR = Rd.contains(X)
            false = 100 * float((inR & (lab == 0)).mean())
            worst = max(worst, false) if name != "box" else worst
            parts.append(f"{name} {(inR & (lab == 1)).sum() / (lab == 1).sum():.3f}/{false:.3f}")
        print(f"beta {beta} gamma {gamma}: worst slice false {worst:.3f} % | coverage/false %: " + " ".join(parts),
              f"| CPU {time.process_time() - t0:.0f} s", flush=True)


if __name__ == "__main__":
    main()
