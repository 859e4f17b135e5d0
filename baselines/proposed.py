"""The proposed method: GP + UGFS expansion of the verified neural base ROA, LCB readout (paper stages A-C).

    python -m baselines.proposed case1
"""

from __future__ import annotations

import sys

from baselines._common import measure
from certroa.pipeline.methods import CORE_ORDER, run_proposed


def run(case: str = "case1", seed: int = 0, smoke: bool = False, core=None, budget: int | None = None) -> dict:
    """ROA size per slice of the expansion on `case`, grown from `core` (a verified Region; default: the neural
    certificate, else the best verified quadratic one, else the SEP ellipsoid)."""
    context = {"regions": {}}
    if core is not None:
        context["regions"][CORE_ORDER[0]] = core
    return measure(case, "proposed", run_proposed, seed=seed, smoke=smoke, context=context, budget=budget)


if __name__ == "__main__":
    r = run(sys.argv[1] if len(sys.argv) > 1 else "case1")
    print(f"proposed on {r['case']}: mean ROA size {r['mean_pct']:.2f}% with {r['queries']} queries "
          f"({r['seconds']:.1f} s)")
