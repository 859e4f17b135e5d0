"""`certroa audit REGION --samples N [--confidence 1-beta] [--seed S] [--oracle andes-regcv1]`: a statistical
bound on the unstable fraction of a saved region (`certroa.evaluation.audit`).

N states are drawn uniformly from the region (fixed before sampling: the file is read as it is), labelled by the
case's oracle (early stable exit only into the foundation's SEP neighbourhood, never into the region under audit),
and the Clopper-Pearson upper bound eps on the unstable fraction is reported: with probability at least
1 - beta over the draw, at most a fraction eps of the region's volume is labelled unstable.  Use a seed that did
not build the region.  Exit code 0 when no sampled state is unstable, 1 otherwise (2: bad input).
"""

from __future__ import annotations

import json
from pathlib import Path

from certroa.commands.check import system_of

#: `--oracle` choices: certroa's own, or ANDES with the unit model named after the dash
ORACLES = ("simulation", "andes-gencls", "andes-regcv1")


def _confidence(text: str) -> float:
    """`0.999999` or `1-1e-6`."""
    text = text.replace(" ", "")
    if text.startswith("1-"):
        return 1.0 - float(text[2:])
    return float(text)


def register(sub) -> None:
    from certroa.commands import add_command

    p = add_command(
        sub, "audit", "Clopper-Pearson bound on the unstable fraction of a saved region (oracle labels of samples)",
        "Draw N states uniformly from a saved region (fixed before sampling), simulate them with the case's oracle "
        "and report eps, an upper bound on the share of the region's volume the oracle labels unstable, holding with "
        "probability at least the confidence over the draw. It is a statement about the oracle's labels, not a "
        "proof; the simulations are not expansion queries. Exit code 0 when no sampled state is unstable, 1 "
        "otherwise, 2 bad input.",
        [("certroa audit runs/case1/regions/proposed.npz --samples 13816",
          "eps = 1e-3 at confidence 1 - 1e-6 if none of the samples is unstable"),
         ("certroa audit runs/case1/regions/flow.npz --samples 1000 --oracle andes-regcv1",
          "does the reduced-model certificate hold on converters with inner loops (ANDES)?"),
         ("certroa audit region.npz --samples 25000 --confidence 1-1e-6 --seed 7 --case mygrid.toml --json a.json",
          "a region saved elsewhere; a seed that did not build it")])
    p.add_argument("region", help="region file written by `certroa run` (DIR/regions/<method>.npz) or Region.save")
    p.add_argument("--samples", type=int, required=True, help="uniform samples N (13816: eps = 1e-3 at confidence "
                   "1 - 1e-6 when none is unstable; `ln(1/beta) / eps` in general)")
    p.add_argument("--confidence", type=_confidence, default=1 - 1e-6, help="1 - beta, e.g. 0.999999 or 1-1e-6 "
                   "(default 1-1e-6)")
    p.add_argument("--seed", type=int, default=1, help="sampling seed; must not be a seed that built the region")
    p.add_argument("--case", default=None, help="case whose oracle labels the samples (default: the case recorded "
                   "in the region file, else the case of the run directory holding it)")
    p.add_argument("--oracle", choices=ORACLES, default="simulation",
                   help="who labels the samples: certroa's simulation oracle (default), or ANDES time-domain "
                   "simulation of the case with classical machines (andes-gencls, the same model, an independent "
                   "simulator) or with REGCV1 virtual-synchronous-generator converters and their inner loops "
                   "(andes-regcv1, the detailed model); the ANDES oracles need `pip install 'certroa[andes]'`")
    p.add_argument("--n-jobs", type=int, default=1, help="oracle worker processes")
    p.add_argument("--json", default=None, help="also write the result as JSON here")
    p.set_defaults(func=run)


def run(args) -> int:
    from certroa.certificates import sep_neighbourhood
    from certroa.errors import ConfigError
    from certroa.evaluation.audit import audit_region
    from certroa.regions import load_region

    if args.samples <= 0:
        raise ConfigError(f"--samples must be a positive count, got {args.samples}")
    region = load_region(args.region)
    system = system_of(region, args.case, Path(args.region))
    oracle = _oracle(args.oracle, system, args.n_jobs)
    res = audit_region(region, oracle, args.samples, args.confidence, seed=args.seed,
                       safe_region=sep_neighbourhood(system))
    print(f"region {region.name!r} (kind {region.kind}, status {region.status}), case {system.name}, "
          f"oracle {args.oracle}")
    print(f"  {res.summary()}")
    print(f"  drawn from the bounding box: {res.drawn} (the region fills about {100 * res.volume_fraction_of_box:.3g} "
          f"% of it); oracle verdicts: {res.reasons}")
    if args.json:
        Path(args.json).write_text(json.dumps({"case": system.name, "oracle": args.oracle, **res.to_dict()},
                                              indent=1))
    return 0 if res.unstable == 0 else 1


def _oracle(name: str, system, n_jobs: int):
    """The labeller `--oracle` names.  The REGCV1 oracle ignores the SEP neighbourhood as an early exit (it is
    proven on the reduced model only; `AndesOracle`), so its labels are T_max labels of the detailed model."""
    if name == "simulation":
        from certroa.oracle import SimulationOracle

        return SimulationOracle(system, n_jobs=n_jobs)
    from certroa.interop.andes import AndesOracle  # raises DependencyError with the install line without ANDES

    return AndesOracle(system, unit=name.split("-", 1)[1].upper(), n_jobs=n_jobs)
