"""Time the expansion loop alone (no measuring) on a case file, from the verified SEP neighbourhood, with cProfile.

    python benchmarks/expansion_profile.py benchmarks/cases/vanderpol.toml '{"budget": 40}'

Prints CPU and wall seconds after every round, the total, and the 35 most expensive calls (cumulative).
"""

import cProfile
import json
import pstats
import sys
import time

import torch

import certroa
from certroa.active import expand
from certroa.certificates import sep_neighbourhood
from certroa.oracle import SimulationOracle
from certroa.settings.expansion import ExpansionSettings


def main() -> None:
    torch.set_num_threads(1)
    system = certroa.load_case(sys.argv[1])
    over = json.loads(sys.argv[2]) if len(sys.argv) > 2 else {}
    st = ExpansionSettings.from_system(system).override(**{"history_every": 1000, "history_samples": 0, **over})
    t0 = time.process_time()

    def progress(row):
        print(f"round {row['round']} queries {row['queries_used']} points {row['points']} "
              f"CPU {time.process_time() - t0:.1f} s wall {row['seconds']:.1f} s", flush=True)

    prof = cProfile.Profile()
    prof.enable()
    res = expand(system, sep_neighbourhood(system), SimulationOracle(system), st, progress=progress)
    prof.disable()
    print(f"total CPU {time.process_time() - t0:.1f} s, queries {res.queries}, stop {res.stop_reason}")
    pstats.Stats(prof).sort_stats("cumulative").print_stats(35)


if __name__ == "__main__":
    main()
