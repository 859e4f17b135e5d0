"""Neural Lyapunov certificate alone: the verified base ROA (paper's Lipschitz column), no expansion.

    python -m baselines.neural case1
"""

from __future__ import annotations

import sys

from baselines._common import measure
from certroa.pipeline.methods import run_neural


def run(case: str = "case1", seed: int = 0, smoke: bool = False) -> dict:
    """ROA size per slice of the neural certificate on `case` (see `baselines._common.measure`)."""
    return measure(case, "neural", run_neural, seed=seed, smoke=smoke)


if __name__ == "__main__":
    r = run(sys.argv[1] if len(sys.argv) > 1 else "case1")
    print(f"{r['method']} on {r['case']}: {r['status']}, mean ROA size {r['mean_pct']:.2f}% ({r['seconds']:.1f} s)")
