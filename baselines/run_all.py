"""Every compared method side by side with the paper's published numbers and the ground truth.

    python -m baselines.run_all --cases case1 case2 [--smoke] [--truth-grid 101]

Per case: one row per slice and a mean row; columns LQR, optimised quadratic, neural (Taylor models), proposed, grid
simulation (the paper's brute force at h = 0.05) and the oracle's ground truth, each certroa value followed by the
paper's in parentheses when the case file has a `[paper]` table.  A method whose stage is missing or fails
shows its status instead.
"""

from __future__ import annotations

import argparse
import time

from certroa.errors import CertroaError

NAMES = ("lqr", "quadratic", "neural", "proposed", "grid_simulation")


def run_case(case: str, seed: int = 0, smoke: bool = False, truth_grid: int = 101) -> dict:
    """`{method: row or error string}` plus `"truth"`: per-slice truth pct."""
    import certroa
    from baselines import grid_simulation, lqr, neural, proposed, quadratic
    from certroa.evaluation import TruthMap, slices_of
    from certroa.oracle import SimulationOracle, truth_slice

    rows: dict = {}
    for name, mod in (("lqr", lqr), ("quadratic", quadratic), ("neural", neural)):
        try:
            rows[name] = mod.run(case, seed=seed, smoke=smoke)
        except (CertroaError, RuntimeError, ValueError) as exc:
            rows[name] = f"{type(exc).__name__}: {exc}"
    core = rows["neural"]["region"] if isinstance(rows.get("neural"), dict) else None
    try:
        rows["proposed"] = proposed.run(case, seed=seed, smoke=smoke, core=core)
    except (CertroaError, RuntimeError, ValueError) as exc:
        rows["proposed"] = f"{type(exc).__name__}: {exc}"
    rows["grid_simulation"] = grid_simulation.run(case, smoke=smoke)
    system = certroa.load_case(case)
    oracle = SimulationOracle(system)
    grid = 31 if smoke else truth_grid
    rows["truth"] = {sl.name: TruthMap(sl, tm.axis, tm.labels).truth_pct
                     for sl in slices_of(system)
                     for tm in [truth_slice(oracle, system, sl.pair, grid=grid, window=sl.window)]}
    return rows


def format_case(case: str, rows: dict) -> str:
    import certroa

    paper = certroa.load_case(case).settings.paper  # the case file's [paper] table (empty for a user's case)
    slices = list(rows["truth"])
    head = "| slice | " + " | ".join(NAMES) + " | ground truth |"
    lines = [f"## {case}", "", head, "|" + "---|" * (len(NAMES) + 2)]

    def cell(name, s):
        r = rows[name]
        if not isinstance(r, dict):
            return "n/a"
        v = r["slices"].get(s) if s else r["mean_pct"]
        p = paper.value(name, s)
        return f"{v:.2f}" + ("" if p is None else f" ({p:.2f})")

    for s in slices + [None]:
        t = rows["truth"][s] if s else sum(rows["truth"].values()) / len(slices)
        lines.append(f"| {s or '**mean**'} | " + " | ".join(cell(n, s) for n in NAMES) + f" | {t:.2f} |")
    lines.append("")
    for n in NAMES:
        r = rows[n]
        if isinstance(r, dict):
            q = "" if r.get("queries") is None else f", {r['queries']} oracle simulations"
            lines.append(f"- {n}: {r['status']}, {r['seconds']:.1f} s{q}")
        else:
            lines.append(f"- {n}: {r}")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", nargs="+", default=["case1", "case2", "case3"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--smoke", action="store_true")
    p.add_argument("--truth-grid", type=int, default=101)
    args = p.parse_args(argv)
    for case in args.cases:
        t0 = time.perf_counter()
        rows = run_case(case, args.seed, args.smoke, args.truth_grid)
        print(format_case(case, rows))
        print(f"\n({case}: {time.perf_counter() - t0:.0f} s; certroa value, paper value in parentheses)\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
