"""Compare two `results.json` files apart from their `timings` block; print every differing path.

    python benchmarks/compare_results.py OLD/results.json NEW/results.json     # exit code 1 when they differ

Used to check that a refactor leaves a run's answers unchanged (`certroa run case1 --seed 0` before and after).
"""

from __future__ import annotations

import argparse
import sys

from certroa.pipeline import results


def differences(old, new, path: str = "") -> list[str]:
    """Every path where `old` and `new` differ (keys only in one side, values, list lengths)."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new)):
            if k not in old or k not in new:
                side = "old" if k in old else "new"
                out.append(f"{path}.{k}: only in {side} = {(old if k in old else new)[k]!r}"[:300])
            else:
                out += differences(old[k], new[k], f"{path}.{k}")
        return out
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        return [d for i, (a, b) in enumerate(zip(old, new, strict=True)) for d in differences(a, b, f"{path}[{i}]")]
    return [] if old == new else [f"{path}: {old!r} -> {new!r}"[:300]]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("old")
    p.add_argument("new")
    args = p.parse_args(argv)
    diffs = differences(results.comparable(results.read(args.old)), results.comparable(results.read(args.new)))
    print("\n".join(diffs) if diffs else "identical apart from timings")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
