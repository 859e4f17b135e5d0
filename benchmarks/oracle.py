"""Oracle throughput: batched `SimulationOracle` vs a per-point `solve_ivp` loop with terminal events.

Same initial states (Case II: one 2-D slice grid and a uniform box sample of the window), same label rule,
same settings (rho_max, eps_s, T_max, rtol, atol) and the same early exits on both sides: the loop stops on
leaving the rho_max ball or on entering the verified SEP neighbourhood (both as terminal events).  The loop
uses scipy's RK45 (the same Dormand-Prince pair) and CasADi's own `Function` for f (the fastest single-point
evaluator here, 23 us per call; `System.f` on one row takes 46 us).  The loop runs on a seeded subset of the
states (it is slow).  Rates are trajectories per second of wall time and of CPU time (process time of the
serial runs; robust when other jobs share the machine).

    python benchmarks/oracle.py --case case2 --grid 201 --box 20000 --loop 300 --n-jobs 2
    python benchmarks/oracle.py --agreement 300        # paper settings vs DOP853 rtol 1e-10, all three cases
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import casadi as ca
import numpy as np
import torch
from scipy.integrate import solve_ivp

from certroa import load_case
from certroa.certificates import sep_neighbourhood
from certroa.oracle import SimulationOracle, box_samples, slice_grid


def loop_labels(system, X, settings, safe):
    """Per-point reference: one `solve_ivp` per state, terminal events for both early exits."""
    F = ca.Function("f", [system.x_sym], [system.f_expr])
    P, c = safe.P, safe.c

    def rhs(t, x):
        return np.asarray(F(x)).ravel()

    def out(t, x):
        return np.linalg.norm(x) - settings.rho_max

    def enter(t, x):
        return x @ P @ x - c

    out.terminal = enter.terminal = True
    out.direction, enter.direction = 1, -1
    labels = np.zeros(len(X), np.int8)
    for k, x0 in enumerate(X):
        if safe.contains(x0[None])[0]:
            labels[k] = 1
            continue
        sol = solve_ivp(rhs, (0, settings.t_max), x0, method="RK45", rtol=settings.rtol, atol=settings.atol,
                        events=[out, enter])
        if sol.status == 1:
            labels[k] = int(len(sol.t_events[1]) > 0)
        else:
            labels[k] = int(np.linalg.norm(sol.y[:, -1]) < settings.eps_s)
    return labels


def dop853_agreement(count: int, seed: int) -> None:
    """Paper settings (T_max by the rule, no safe region) vs DOP853 rtol 1e-10, atol 1e-12, per paper case."""
    for case in ("case1", "case2", "case3"):
        system = load_case(case)
        oracle = SimulationOracle(system)
        X = box_samples(system, count, seed=seed)
        ours = oracle.label(X).labels
        F = ca.Function("f", [system.x_sym], [system.f_expr])
        st = oracle.settings

        def out(t, x, rho=st.rho_max):
            return np.linalg.norm(x) - rho

        def rhs(t, x, F=F):
            return np.asarray(F(x)).ravel()

        out.terminal, out.direction = True, 1
        ref = np.zeros(count, np.int8)
        for k, x0 in enumerate(X):
            sol = solve_ivp(rhs, (0, st.t_max), x0, method="DOP853",
                            rtol=1e-10, atol=1e-12, events=out)
            ref[k] = int(sol.status == 0 and np.linalg.norm(sol.y[:, -1]) < st.eps_s)
        print(f"{case}: T_max {st.t_max:.1f} s, stable {ref.mean():.3f}, agreement with DOP853 "
              f"{int((ref == ours).sum())}/{count}")


def near_boundary(labels_grid: np.ndarray, i: int, j: int) -> bool:
    """True if a grid neighbour (8-neighbourhood, one grid step) has the other label."""
    g = labels_grid.shape[0]
    nb = labels_grid[max(i - 1, 0):min(i + 2, g), max(j - 1, 0):min(j + 2, g)]
    return bool(np.any(nb != labels_grid[i, j]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="case2")
    ap.add_argument("--slice", default="x1,x3")
    ap.add_argument("--grid", type=int, default=201)
    ap.add_argument("--box", type=int, default=20000)
    ap.add_argument("--loop", type=int, default=300, help="states per map given to the per-point loop")
    ap.add_argument("--n-jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--agreement", type=int, default=0, metavar="N",
                    help="instead: label agreement with DOP853 (rtol 1e-10) on N box states per paper case")
    a = ap.parse_args()
    torch.set_num_threads(1)
    if a.agreement:
        return dop853_agreement(a.agreement, a.seed)
    system = load_case(a.case)
    safe = sep_neighbourhood(system)
    pair = tuple(int(t.lstrip("x")) - 1 for t in a.slice.split(","))
    axis, Xs = slice_grid(system, pair, a.grid)
    Xb = box_samples(system, a.box, seed=a.seed)
    rng = np.random.default_rng(a.seed)
    print(f"{a.case}, {platform.machine()}, {os.cpu_count()} cores, torch threads 1, load average "
          f"{os.getloadavg()[0]:.1f} at start")
    serial = SimulationOracle(system)
    pool = SimulationOracle(system, n_jobs=a.n_jobs) if a.n_jobs > 1 else None
    st = serial.settings
    print(f"settings: rho_max {st.rho_max}, eps_s {st.eps_s}, T_max {st.t_max:.2f} s, rtol {st.rtol}, "
          f"atol {st.atol}, safe region {safe.name} (radius {safe.evidence['radius']:.4g})")
    for o in filter(None, (serial, pool)):
        o.label(Xs[::997], safe_region=safe)  # start the workers and trace the step outside the timings
    for name, X in ((f"slice {a.slice} {a.grid}x{a.grid}", Xs), (f"box {a.box}", Xb)):
        w0, c0 = time.perf_counter(), time.process_time()
        res = serial.label(X, safe_region=safe)
        w_b, c_b = time.perf_counter() - w0, time.process_time() - c0
        if pool is not None:
            w0 = time.perf_counter()
            res_p = pool.label(X, safe_region=safe)
            w_p = time.perf_counter() - w0
            assert np.array_equal(res_p.labels, res.labels) and np.array_equal(res_p.t_decide, res.t_decide)
        sub = np.sort(rng.choice(len(X), size=min(a.loop, len(X)), replace=False))
        w0, c0 = time.perf_counter(), time.process_time()
        ref = loop_labels(system, X[sub], st, safe)
        w_l, c_l = time.perf_counter() - w0, time.process_time() - c0
        bad = sub[ref != res.labels[sub]]
        m, k = len(X), len(sub)
        print(f"{name}: stable {res.labels.mean():.3f}, {res.reason_counts()}")
        print(f"    loop (solve_ivp RK45, 1 core):   {k / w_l:8.1f} traj/s wall, {k / c_l:8.1f} traj/s CPU "
              f"({k} states, {w_l:.1f} s wall, {c_l:.1f} s CPU)")
        print(f"    batched, 1 core:                 {m / w_b:8.0f} traj/s wall, {m / c_b:8.0f} traj/s CPU "
              f"({m} states, {w_b:.1f} s wall, {c_b:.1f} s CPU)  ratio {m / c_b / (k / c_l):.0f}x CPU, "
              f"{m / w_b / (k / w_l):.0f}x wall")
        if pool is not None:
            print(f"    batched, n_jobs {a.n_jobs}:               {m / w_p:8.0f} traj/s wall "
                  f"({w_p:.1f} s)  ratio {m / w_p / (k / w_l):.0f}x wall; labels and decision times identical "
                  "to 1 core")
        print(f"    label agreement on the loop's states: {k - len(bad)}/{k}", end="")
        if name.startswith("slice") and len(bad):
            grid = res.labels.reshape(a.grid, a.grid)
            near = sum(near_boundary(grid, j // a.grid, j % a.grid) for j in bad)
            print(f"; disagreements within one grid step of the boundary: {near}/{len(bad)}", end="")
        print()
    if pool is not None:
        pool.close()

if __name__ == "__main__":
    main()
