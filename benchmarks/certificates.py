"""Benchmark: LQR (control.lyap, Q = I) and optimised (cvxpy + clarabel) quadratic certificates on the cases.

For each case: the verified level of each baseline (bisection with the sound verifier), the verification
time, and the ROA size of the paper's metric: % of each 2-D slice window `[-w, w]^2` (other coordinates 0)
inside the certified ellipsoid, by Monte Carlo with `system.evaluation.samples` (seeded) and, as a
cross-check, the exact area `pi c / sqrt(det P_ab)` of the slice ellipse clipped... (exact only when the
slice ellipse lies inside the window; marked otherwise).  Regions are saved under `--out` and reloaded.

    python benchmarks/certificates.py --cases case1 case2 case3 --out /tmp/certroa_quadratic
    python benchmarks/certificates.py --battery --out /tmp/certroa_quadratic   # soundness battery on them
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import certroa
from certroa.certificates import (
    CertificateSettings,
    certify_quadratic,
    lqr_matrix,
    optimise_quadratic,
    sep_neighbourhood,
)


def slice_percent(region, system, pair, samples: int, seed: int) -> tuple[float, float | None]:
    """(Monte-Carlo %, exact % or None) of the slice window covered by the ellipsoid region."""
    w = system.evaluation.window
    rng = np.random.default_rng(seed)
    X = np.zeros((samples, system.n))
    X[:, list(pair)] = rng.uniform(-w, w, (samples, 2))
    mc = 100.0 * float(region.contains(X).mean())
    Pab = region.P[np.ix_(pair, pair)]
    half = np.sqrt(region.c * np.diag(np.linalg.inv(Pab)))
    exact = 100.0 * np.pi * region.c / np.sqrt(np.linalg.det(Pab)) / (2 * w) ** 2 if np.all(half <= w) else None
    return mc, exact


def run_case(name: str, out: Path, max_cells: int, seed: int) -> dict:
    system = certroa.load_case(name)
    E = sep_neighbourhood(system)
    settings = CertificateSettings(max_cells=max_cells)
    res = {}
    t0 = time.perf_counter()
    P_lqr = lqr_matrix(system)
    lqr = certify_quadratic(system, P_lqr, method="lqr_lyap_QI", exclude=E, settings=settings)
    res["lqr"] = (lqr, time.perf_counter() - t0)
    t0 = time.perf_counter()
    P_opt, hist = optimise_quadratic(system, lqr.P / lqr.c, seed=seed)
    t_prop = time.perf_counter() - t0
    opt = certify_quadratic(system, P_opt, method="optimised_sdp", exclude=E, settings=settings, c_init=0.25)
    res["optimised"] = (opt, time.perf_counter() - t0)
    rows = {}
    for key, (region, wall) in res.items():
        path = region.save(out / f"{name}_{key}.npz")
        back = certroa.load_region(path)
        assert back.status == "verified" and np.isclose(back.c, region.c)
        sl = {system.evaluation.slice_name(p): slice_percent(region, system, p, system.evaluation.samples, seed)
              for p in system.evaluation.slices}
        ev = region.evidence
        rows[key] = {"level": region.c, "slices": sl, "mean_mc": float(np.mean([v[0] for v in sl.values()])),
                     "final_verification_s": ev["timings"]["final_verification_s"],
                     "bisection_s": ev["timings"]["bisection_s"], "wall_s": wall,
                     "cells": ev["verdict"]["n_cells"], "history": ev["history"]}
    rows["optimised"]["proposal_s"] = t_prop
    rows["optimised"]["proposal_history"] = hist
    rows["sep_radius"] = E.evidence["radius"]
    return rows


def battery_on_saved(out: Path, names, n: int = 10_000, seed: int = 0) -> None:
    """Run the shared soundness battery (tests/soundness.py) on every saved certificate."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from soundness import battery

    for name in names:
        system = certroa.load_case(name)
        for key in ("lqr", "optimised"):
            region = certroa.load_region(out / f"{name}_{key}.npz")
            t0 = time.perf_counter()
            r = battery(system, region, n=n, seed=seed)
            print(name, key, f"battery: {r.n_unstable} unstable of {r.X.shape[0]}",
                  f"({time.perf_counter() - t0:.1f}s)", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cases", nargs="+", default=["case1", "case2", "case3"])
    ap.add_argument("--out", default="/tmp/certroa_quadratic")
    ap.add_argument("--max-cells", type=int, default=1_000_000, help="cell budget per verifier call")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--battery", action="store_true", help="only run the soundness battery on saved results")
    a = ap.parse_args()
    out = Path(a.out)
    if a.battery:
        return battery_on_saved(out, a.cases, seed=a.seed)
    out.mkdir(parents=True, exist_ok=True)
    for name in a.cases:
        rows = run_case(name, out, a.max_cells, a.seed)
        (out / f"{name}.json").write_text(json.dumps(rows, indent=1, default=str))
        for key in ("lqr", "optimised"):
            r = rows[key]
            print(name, key, f"c={r['level']:.5g}", f"mean={r['mean_mc']:.2f}%",
                  f"verify={r['final_verification_s']:.1f}s", f"bisection={r['bisection_s']:.1f}s",
                  {k: round(v[0], 2) for k, v in r["slices"].items()}, flush=True)


if __name__ == "__main__":
    main()
