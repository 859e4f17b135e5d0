"""Benchmark: how much of a 2-D case's true ROA a box-and-level-set certificate built on the exact Zubov cost can
cover, per verification box `[-R, R]^2`.

The neural certificate claims `{V <= c} ∩ [-R, R]^n` with `V > c` proven on the box's faces.  For the exact
Zubov cost `J(x0) = int ||x||^2 dt` (V = mu J up to the network's fit), the largest such c is `min J` over the
faces' stable states, so the share of the true ROA inside `{J < min_faces J}` is the ceiling of any Zubov-trained V
on that box: what the fit can reach at best, before any verification.  J by the fixed-step RK4 of `zubov.py`,
integrated until `x^T L x <= 0.05` (L the linearisation's cost to go, added then); labels by the oracle.

    OPENBLAS_NUM_THREADS=1 python benchmarks/neural_zubov_ceiling.py --case case1 --grid 61 --R 1.0 1.5 2.0
"""

from __future__ import annotations

import argparse

import numpy as np

import certroa
from certroa.certificates.neural.zubov import default_dt, trajectory_costs
from certroa.certificates.sep_neighbourhood import lyapunov_matrix
from certroa.oracle import SimulationOracle
from certroa.regions import QuadraticSublevel


def costs(system, oracle, X, stop):
    labels = np.asarray(oracle.label(X).labels)
    J = np.full(X.shape[0], np.inf)
    if (labels == 1).any():
        st = oracle.settings
        J[labels == 1] = trajectory_costs(system, X[labels == 1], dt=default_dt(system), t_max=float(st.t_max),
                                          rho_max=float(st.rho_max), stop=stop)
    return labels, J


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default="case1")
    ap.add_argument("--grid", type=int, default=61)
    ap.add_argument("--R", type=float, nargs="+", default=[1.0, 1.2, 1.5, 2.0, 3.0])
    args = ap.parse_args()
    system = certroa.load_case(args.case)
    if system.n != 2:
        raise SystemExit("a 2-D case only (the faces are sampled on a line grid)")
    oracle = SimulationOracle(system)
    stop = QuadraticSublevel(lyapunov_matrix(system.A, np.eye(2)), 0.05)
    w = system.evaluation.window
    g = np.linspace(-w, w, args.grid)
    X = np.array([[a, b] for a in g for b in g])
    labels, J = costs(system, oracle, X, stop)
    truth = float(np.mean(labels == 1))
    print(f"{args.case}: true ROA {100 * truth:.2f} % of the window ({args.grid} x {args.grid} grid)")
    print("| R | min J on the faces | window % with J below it | share of the true ROA |\n|---|---|---|---|")
    for R in args.R:
        t = np.linspace(-R, R, 201)
        F = np.vstack([np.c_[t, np.full_like(t, R)], np.c_[t, np.full_like(t, -R)],
                       np.c_[np.full_like(t, R), t], np.c_[np.full_like(t, -R), t]])
        c = costs(system, oracle, F, stop)[1].min()
        share = float(np.mean(J < c))
        print(f"| {R:g} | {c:.4g} | {100 * share:.2f} | {share / truth:.3f} |")


if __name__ == "__main__":
    main()
