"""ANDES cross-check (issue 18): trajectory agreement, labelling throughput, and how far the reduced-model
certificates carry on the REGCV1 detailed model.  Results go to `benchmarks/results/andes.md` (by hand) from the
JSON this script writes to `benchmarks/results/andes_<part>.json`.

    python benchmarks/andes_crosscheck.py agreement                      # 20 states per case, 30 s, h 0.02 / 0.01
    python benchmarks/andes_crosscheck.py throughput --states 128        # same states: certroa, GENCLS, REGCV1
    python benchmarks/andes_crosscheck.py regions --samples 1000         # verified regions on the detailed model
    python benchmarks/andes_crosscheck.py tuning                         # REGCV1 gain scan behind REGCV1_TUNING

Every random step takes `--seed`.  Times: wall and CPU (process time; ANDES and the oracle run in this process).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from datetime import date
from pathlib import Path

import numpy as np
import torch
from scipy.integrate import solve_ivp
from scipy.stats import beta

import certroa
from certroa.certificates import certify_quadratic, lqr_matrix
from certroa.interop.andes import REGCV1_TUNING, AndesOracle, AndesSimulator, grid_data
from certroa.oracle import SimulationOracle, box_samples, label_trajectory
from certroa.regions import load_region
from certroa.systems.network import Line, Unit, admittance

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"
CACHE = ROOT / "runs" / "andes_crosscheck"
CASES = {"case1": "case1", "case2": "case2", "case3": "case3", "user": str(ROOT / "tests/data/andes_user_case.toml")}
NEURAL = {"case1": "neural_case1_R1.npz", "case2": "neural_case2.npz", "case3": "neural_case3_R01.npz"}


def header() -> dict:
    return {"machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}",
            "date": date.today().isoformat(), "load_at_start": os.getloadavg()[0], "command": " ".join(sys.argv)}


def save(part: str, doc: dict) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / f"andes_{part}.json").write_text(json.dumps(doc, indent=1, default=float))
    print(f"wrote {OUT / f'andes_{part}.json'}")


def timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def stable_and_unstable(system, k: int, seed: int):
    """The tests' selection (tests/interop/conftest.py): k stable then k unstable states by certroa's oracle."""
    w = system.evaluation.window
    rng = np.random.default_rng(seed)
    X = np.concatenate([rng.uniform(-w, w, (150, system.n)), rng.uniform(-w / 2, w / 2, (150, system.n))])
    X = X[rng.permutation(len(X))]
    lab = SimulationOracle(system).label(X).labels
    pick = np.concatenate([np.flatnonzero(lab == 1)[:k], np.flatnonzero(lab == 0)[:k]])
    return X[pick], lab[pick]


# -- agreement ------------------------------------------------------------------------------------------
def reference(system, X0, t):
    """certroa's model, DOP853 rtol 1e-10, at the times `t`."""
    def rhs(_, x):
        return system.f(x[None])[0]

    return np.stack([solve_ivp(rhs, (0, t[-1]), x0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=t).y.T
                     for x0 in X0])


def agreement(a) -> None:
    rows = []
    for name, spec in CASES.items():
        if a.only and name not in a.only.split(","):
            continue
        system = certroa.load_case(spec)
        X0, lab = stable_and_unstable(system, 10, a.seed)
        row = {"case": name, "states": len(X0), "stable": int(lab.sum())}
        for h in (0.02, 0.01):
            sim = AndesSimulator(system, copies=len(X0), h=h)
            (t, X, _), wall, cpu = timed(lambda sim=sim, X0=X0: sim.simulate(X0, 30.0))
            ref = reference(system, X0, t)
            dev = np.abs(X - ref).max(axis=(1, 2))
            size = np.abs(ref).max(axis=(1, 2))
            row[f"h{h}"] = {"max_dev_stable": dev[lab == 1].max(), "max_dev_unstable": dev[lab == 0].max(),
                            "max_rel_unstable": (dev / np.maximum(size, 1.0))[lab == 0].max(), "cpu_s": cpu,
                            "wall_s": wall}
        ours = SimulationOracle(system).label(X0)
        andes, wall, cpu = timed(lambda s=system, X0=X0: AndesOracle(s, copies=len(X0)).label(X0))
        row["labels_equal"] = int((andes.labels == ours.labels).sum())
        row["reasons_equal"] = int((andes.reasons == ours.reasons).sum())
        row["t_max"], row["label_cpu_s"], row["label_wall_s"] = ours.settings["t_max"], cpu, wall
        print(row, flush=True)
        rows.append(row)
        # after every case: a long run cut short keeps its rows
        save("agreement" + ("_" + a.tag if a.tag else ""), {**header(), "rows": rows})


# -- throughput -----------------------------------------------------------------------------------------
def throughput(a) -> None:
    rows = []
    for name in ("case1", "case2", "case3"):
        system = certroa.load_case(name)
        X = box_samples(system, a.states, seed=a.seed)
        SimulationOracle(system).label(X[:8])  # trace the oracle's step outside the timing
        ref, w0, c0 = timed(lambda s=system, X=X: SimulationOracle(s).label(X))
        row = {"case": name, "states": a.states, "stable": float(ref.labels.mean()), "t_max": ref.settings["t_max"],
               "certroa": {"wall_s": w0, "cpu_s": c0}}
        for unit in ("GENCLS", "REGCV1"):
            ora = AndesOracle(system, unit=unit, copies=a.copies)
            res, w, c = timed(lambda o=ora, X=X: o.label(X))
            row[unit] = {"wall_s": w, "cpu_s": c, "agree": int((res.labels == ref.labels).sum()),
                         "unstable_where_certroa_stable": int(((res.labels == 0) & (ref.labels == 1)).sum()),
                         "stable_where_certroa_unstable": int(((res.labels == 1) & (ref.labels == 0)).sum())}
        print(row, flush=True)
        rows.append(row)
    save("throughput", {**header(), "copies": a.copies, "rows": rows})


# -- regions on the detailed model ----------------------------------------------------------------------
def quadratic_box(region):
    r = np.sqrt(region.c * np.diag(np.linalg.inv(region.P)))
    return -r, r


def sample_region(region, box, count: int, rng):
    """`count` uniform samples of `region` by rejection from its bounding `box`; also the acceptance rate."""
    lo, hi = (np.asarray(b, float) for b in box)
    got, drawn = [], 0
    while sum(len(g) for g in got) < count:
        Z = rng.uniform(lo, hi, (20_000, lo.size))
        drawn += len(Z)
        got.append(Z[region.contains(Z)])
    return np.concatenate(got)[:count], sum(len(g) for g in got) / drawn


def regions_of(name: str, system, run: str = ""):
    path = CACHE / f"lqr_{name}.npz"
    if path.exists():
        lqr = load_region(path)
    else:
        lqr = certify_quadratic(system, lqr_matrix(system), name="lqr")
        CACHE.mkdir(parents=True, exist_ok=True)
        lqr.save(path)
    neural = load_region(ROOT / "tests" / "data" / NEURAL[name])
    out = [("neural", neural, neural.bounding_box()), ("lqr", lqr, quadratic_box(lqr))]
    for path in sorted(Path(run).glob("regions/*.npz")) if run else []:  # a run's own regions (flow, ...)
        region = load_region(path)
        if region.kind == "verified" and region.status == "verified" and path.stem not in ("neural", "lqr"):
            out.append((path.stem, region, region.bounding_box()))
    return out


def sep_currents(grid) -> np.ndarray:
    """|I_i| at the SEP (p.u., system base): the network current injected by each unit."""
    if grid.kind == "smib":
        X = grid.lines[0][3]
        return np.abs((grid.E * np.exp(1j * grid.sep) - grid.v_inf) / (1j * X))
    units = [Unit(h, d, e, p, g, b) for h, d, e, p, g, b in
             zip(grid.H, grid.D, grid.E, grid.P, grid.G_shunt, grid.B_shunt, strict=True)]
    Y = admittance(units, [Line(i + 1, j + 1, R, X, Bh) for i, j, R, X, Bh in grid.lines])
    return np.abs(Y @ (grid.E * np.exp(1j * grid.sep)))


def label_detailed(oracle: AndesOracle, X):
    """REGCV1 labels (certroa's rule, no safe region) and each trajectory's peak current per unit (m, N)."""
    s = oracle.settings
    labels, reasons, peak = [], [], []
    for i in range(0, len(X), oracle.chunk_size):
        t, trajs, alg = oracle.sim.simulate(X[i:i + oracle.chunk_size], float(s.t_max),
                                           stop=lambda tr: bool(np.any(~(np.linalg.norm(tr, axis=1) < s.rho_max))),
                                           algebraic=("Id", "Iq"))
        cur = np.hypot(alg["Id"], alg["Iq"])
        for r in range(len(trajs)):
            lab, why, _, k = label_trajectory(t, trajs[r], s)
            labels.append(lab)
            reasons.append(why)
            peak.append(cur[r, :k + 1].max(axis=0))
        print(f"  {min(i + oracle.chunk_size, len(X))}/{len(X)} labelled", flush=True)
    return np.array(labels), np.array(reasons), np.array(peak)


def clopper_pearson_upper(k: int, n: int, conf: float = 0.95) -> float:
    """One-sided upper confidence bound on a binomial proportion (k of n)."""
    return 1.0 if k >= n else float(beta.ppf(conf, k + 1, n - k))


def regions(a) -> None:
    rows = []
    names = a.cases.split(",")
    converter = {**REGCV1_TUNING, **json.loads(a.converter)}
    tag = "_".join(names) + ("_" + a.tag if a.tag else "")
    for name in names:
        system = certroa.load_case(name)
        grid = grid_data(system)
        i_sep = sep_currents(grid)
        for kind, region, box in regions_of(name, system, a.run):
            if kind not in a.kinds.split(","):
                continue
            assert region.kind == "verified" and region.status == "verified", (name, kind, region.status)
            rng = np.random.default_rng(a.seed)
            X, acc = sample_region(region, box, a.samples, rng)
            red = SimulationOracle(system).label(X)  # the reduced model: a verified region must be all stable
            ora = AndesOracle(system, unit="REGCV1", copies=a.copies, converter=converter)
            (lab, why, peak), wall, cpu = timed(lambda o=ora, X=X: label_detailed(o, X))
            sized = i_sep >= 0.1
            ratio = (peak[:, sized] / i_sep[sized]).max(axis=1)
            k = int((lab == 0).sum())
            row = {"case": name, "region": kind, "samples": len(X), "acceptance": acc,
                   "reduced_unstable": int((red.labels == 0).sum()), "regcv1_unstable": k,
                   "cp95_upper": clopper_pearson_upper(k, len(X)),
                   "reasons": {r: int((why == r).sum()) for r in np.unique(why)},
                   "i_sep": i_sep.tolist(), "peak_over_sep_median": float(np.median(ratio)),
                   "peak_over_sep_max": float(ratio.max()), "share_peak_over_1.5": float((ratio > 1.5).mean()),
                   "share_peak_over_1.2": float((ratio > 1.2).mean()), "wall_s": wall, "cpu_s": cpu,
                   "unstable_states": X[lab == 0][:20].tolist(),
                   "norm_unstable_median": float(np.median(np.linalg.norm(X[lab == 0], axis=1))) if k else None,
                   "norm_all_median": float(np.median(np.linalg.norm(X, axis=1)))}
            print({k_: v for k_, v in row.items() if k_ != "unstable_states"}, flush=True)
            rows.append(row)
            save(f"regions_{tag}", {**header(), "converter": converter, "copies": a.copies, "rows": rows})


# -- REGCV1 tuning scan -----------------------------------------------------------------------------------
def tuning(a) -> None:
    def gains(kpv, kiv, kpi, kii, tc):
        return {"Kpvd": kpv, "Kpvq": kpv, "Kivd": kiv, "Kivq": kiv, "KpId": kpi, "KpIq": kpi, "KiId": kii,
                "KiIq": kii, "Tc": tc}

    grid = [("ANDES defaults", gains(0.5, 0.02, 0.2, 0.01, 0.01)), ("voltage PI 2 + 1/s", gains(2, 1, 0.2, 0.01, 0.01)),
            ("voltage PI 5 + 1/s, Tc 2 ms", gains(5, 1, 0.2, 0.01, 0.002)),
            ("voltage PI 20 + 50/s, current PI defaults", gains(20, 50, 0.2, 0.01, 0.002)),
            ("voltage PI 20 + 50/s, current PI 0 + 1/s", gains(20, 50, 0.0, 1.0, 0.002)),
            ("REGCV1_TUNING", REGCV1_TUNING), ("REGCV1_TUNING, Tc 10 ms", {**REGCV1_TUNING, "Tc": 0.01})]
    rows = []
    for label, conv in grid:
        row = {"setting": label, "converter": conv}
        for name, spec in CASES.items():
            system = certroa.load_case(spec)
            ev = AndesSimulator(system, copies=1, unit="REGCV1", converter=conv).eigenvalues()
            ev = ev[np.abs(ev) > 1e-7]
            row[name] = {"max_real": float(ev.real.max()),
                         "swing_shift": float(max(np.min(np.abs(ev - lam)) for lam in system.eigenvalues)),
                         "slowest_decay": float(np.sort(-ev.real)[0])}
        print(row, flush=True)
        rows.append(row)
    save("tuning", {**header(), "rows": rows})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part", choices=("agreement", "throughput", "regions", "tuning"))
    ap.add_argument("--states", type=int, default=128, help="throughput: window samples per case")
    ap.add_argument("--samples", type=int, default=1000, help="regions: uniform samples per region")
    ap.add_argument("--cases", default="case1,case2,case3", help="regions: which cases")
    ap.add_argument("--copies", type=int, default=64, help="states per ANDES run")
    ap.add_argument("--converter", default="{}", help='regions: REGCV1 overrides of REGCV1_TUNING, JSON ({"Tc": 0.01})')
    ap.add_argument("--kinds", default="neural,lqr", help="regions: which regions")
    ap.add_argument("--tag", default="", help="regions: suffix of the JSON file name")
    ap.add_argument("--run", default="", help="regions: also every verified region of this run directory "
                    "(DIR/regions/*.npz, e.g. flow), one case per call")
    ap.add_argument("--only", default="", help="agreement: a comma list of CASES keys to run (default all)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    torch.set_num_threads(1)
    print(header(), flush=True)
    {"agreement": agreement, "throughput": throughput, "regions": regions, "tuning": tuning}[a.part](a)


if __name__ == "__main__":
    main()
