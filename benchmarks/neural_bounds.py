r"""Benchmark: the neural verifier's cell bounds on one stored certificate (same level, exclusion and domain; one run,
ratios within it): interval, first-order Taylor models (`affine.py`) and backward linear bound propagation
(`crown.py`), with and without the per-cell multipliers.

    OPENBLAS_NUM_THREADS=1 python benchmarks/neural_bounds.py --region tests/data/neural_case2_R08.npz --case case2
    OPENBLAS_NUM_THREADS=1 python benchmarks/neural_bounds.py --region ... --case ... --cells 4000 --variants none

Part 1 (`--cells K`, default 2000): the cells the verifier really tests (those needing a Lie bound, recorded during
one `verify_level` call with the Taylor models, then K of them drawn with a seed); on exactly those cells, per
bound: median and 90 % quantile of the overestimate `bound - max sampled Vdot` (300 samples per cell), the share
of cells where it is the tighter, the share proven (`bound < 0` on cell ∩ {V <= c} \ E, multipliers on), and CPU
seconds per 1000 cells.  Part 2 (`--variants`): one full `verify_level` call per variant: verdict, cells, wall and
CPU seconds.  Writes markdown tables to stdout (paste into benchmarks/results/neural.md).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import certroa
from certroa.certificates import (
    QuadraticCandidate,
    VerifierSettings,
    certificate_region,
    sep_neighbourhood,
    verify_level,
)
from certroa.certificates.neural import NeuralCandidate, NeuralSublevel
from certroa.regions import QuadraticSublevel, Union

VARIANTS = {  # name: (label, NeuralCandidate bounds, multipliers)
    "interval": ("interval, no multipliers (session 2)", "interval", False),
    "interval+m": ("interval + multipliers", "interval", True),
    "affine": ("Taylor models, no multipliers", "affine", False),
    "affine+m": ("Taylor models + multipliers", "affine", True),
    "crown+m": ("backward (CROWN) + multipliers", "crown", True),
    "both+m": ("Taylor models and CROWN, min-combined, + multipliers", "affine+crown", True),
}


class _Recorder(NeuralCandidate):
    """The Taylor-model candidate that records every cell it is asked a Lie bound for."""

    def __init__(self, net):
        super().__init__(net, bounds="affine")
        self.cells = []

    def bounds_and_lie(self, system, lo, hi, level=None, exclude=None, lie=True):
        self.cells.append((np.array(lo), np.array(hi)))
        return super().bounds_and_lie(system, lo, hi, level, exclude, lie)


def compare_cells(system, region, E, k: int, seed: int = 0) -> None:
    """Part 1 of the module docstring."""
    from certroa.certificates.neural import affine as af
    from certroa.certificates.neural import crown as cr

    rec = _Recorder(region.net)
    verify_level(system, rec, region.c, exclude=E, domain=(region.lo, region.hi),
                 settings=VerifierSettings(max_cells=200_000, roundoff=1e-9))
    lo, hi = (np.concatenate(a) for a in zip(*rec.cells, strict=True))
    rng = np.random.default_rng(seed)
    pick = rng.choice(lo.shape[0], size=min(k, lo.shape[0]), replace=False)
    lo, hi = lo[pick], hi[pick]
    cand = NeuralCandidate(region.net)
    top = np.array([cand.lie(system, rng.uniform(lo[j], hi[j], (300, lo.shape[1]))).max() for j in range(lo.shape[0])])
    rows = {}
    net = region.net
    for name, fn in (("Taylor models (affine.py)", lambda m: af.lie_upper(net, system, lo, hi, *m)),
                     ("CROWN backward pass alone", lambda m: cr.lie_upper(net, system, lo, hi, *m, combine=False)),
                     ("CROWN, min with its JVP Taylor model (crown.py)",
                      lambda m: cr.lie_upper(net, system, lo, hi, *m))):
        c = time.process_time()
        plain = fn((None, None))
        t = time.process_time() - c
        rows[name] = (plain, fn((region.c, E)), t)
    ref = rows["Taylor models (affine.py)"][0]
    print(f"{lo.shape[0]} cells drawn (seed {seed}) of {sum(len(c[0]) for c in rec.cells)} the verifier bounded; "
          f"median half-width {np.median(0.5 * (hi - lo)):.3g}\n")
    print("| bound | median overestimate | 90 % overestimate | tighter than Taylor | proven (multipliers) "
          "| CPU s / 1000 cells |")
    print("|---|---|---|---|---|---|")
    for name, (plain, mult, t) in rows.items():
        over = plain - top
        print(f"| {name} | {np.median(over):.3g} | {np.quantile(over, 0.9):.3g} | {np.mean(plain < ref):.2f} | "
              f"{np.mean(mult < 0):.3f} | {1000 * t / lo.shape[0]:.2f} |", flush=True)
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--region", required=True)
    ap.add_argument("--case", required=True)
    ap.add_argument("--max-cells", type=int, default=2_000_000)
    ap.add_argument("--cells", type=int, default=2000, help="cells of part 1 (0: skip)")
    ap.add_argument("--variants", nargs="*", default=["affine+m", "crown+m", "both+m"],
                    help=f"part 2 variants ({', '.join(VARIANTS)}; 'none' to skip)")
    args = ap.parse_args()
    system, region = certroa.load_case(args.case), certroa.load_region(args.region)
    if isinstance(region, Union):  # a certificate S ∪ E of certify_neural: its neural member
        region = next(m for m in region.members if isinstance(m, NeuralSublevel))
    info = region.evidence["exclude"]
    # the exclusion must be a proven set (issue #14): the stored one is re-verified (not timed)
    P = QuadraticSublevel(np.asarray(info["P"]), info["c"]).P
    E = certificate_region(P, verify_level(system, QuadraticCandidate(P), float(info["c"]),
                                           exclude=sep_neighbourhood(system),
                                           settings=VerifierSettings(max_cells=args.max_cells)), method="exclusion")
    print(f"{args.case}, level {region.c:.4g}, domain half-width {float(np.max(region.hi)):.3g}, "
          f"max_cells {args.max_cells}\n")
    if args.cells:
        compare_cells(system, region, E, args.cells)
    chosen = [v for v in args.variants if v != "none"]
    if not chosen:
        return
    print("| bounds | status | cells | wall s | CPU s | cells / s |")
    print("|---|---|---|---|---|---|")
    for label, bounds, mult in (VARIANTS[v] for v in chosen):
        s = VerifierSettings(max_cells=args.max_cells, roundoff=1e-9, multipliers=mult)
        w, c = time.perf_counter(), time.process_time()
        v = verify_level(system, NeuralCandidate(region.net, bounds=bounds), region.c, exclude=E,
                         domain=(region.lo, region.hi), settings=s)
        w, c = time.perf_counter() - w, time.process_time() - c
        print(f"| {label} | {v.status} | {v.n_cells} | {w:.1f} | {c:.1f} | {v.n_cells / w:.0f} |", flush=True)


if __name__ == "__main__":
    main()
