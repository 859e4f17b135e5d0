"""CPU seconds of the flow certifier as `certroa run` calls it, and a digest of what it proved (to compare code).

    python benchmarks/flow_run_speed.py case1 --run /tmp/s5c1 [--max-boxes 5000] [--out boxes.npz] [--profile]
    python benchmarks/flow_run_speed.py benchmarks/cases/pendulum.toml --max-boxes 3000      # K = the SEP ellipsoid

K is the run's `flow_core` (the union of its trusted neural / quadratic / lqr regions) with `--run DIR`, else the
SEP ellipsoid; the settings are the case's `[flow]` defaults (`--max-boxes` overrides the box budget).  Prints the
process CPU seconds of `certify_flow`, its statistics, a BLAKE2b digest of every proven-box array and the flow proof
record's digest: two versions of the code prove the same when the digests agree (benchmarks/results/pipeline.md,
session 8).  `--profile` adds a cProfile listing (cumulative).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time

import numpy as np


def main(argv=None) -> int:
    from certroa.certificates import sep_neighbourhood
    from certroa.certificates.flow import certify_flow
    from certroa.pipeline.config import PipelineConfig
    from certroa.pipeline.methods.flow import flow_core
    from certroa.regions import load_region
    from certroa.systems import load_case

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("case")
    p.add_argument("--run", default=None, help="run directory whose regions make K (default: the SEP ellipsoid)")
    p.add_argument("--max-boxes", type=int, default=None)
    p.add_argument("--out", default=None, help="save the proven boxes (.npz)")
    p.add_argument("--profile", action="store_true")
    a = p.parse_args(argv)
    system = load_case(a.case)
    st = PipelineConfig.build(system).settings.flow
    if a.max_boxes is not None:
        st = st.replace(max_boxes=a.max_boxes)
    if a.run:
        regions = {m: load_region(f"{a.run}/regions/{m}.npz") for m in ("neural", "quadratic", "lqr")}
        names, K = flow_core(system, regions)
    else:
        names, K = ["sep_neighbourhood"], sep_neighbourhood(system)
    prof = None
    if a.profile:
        import cProfile
        prof = cProfile.Profile()
        prof.enable()
    c0 = time.process_time()
    region = certify_flow(system, K, st, slices="all", box=st.window_box, progress=False)
    cpu = time.process_time() - c0
    if prof is not None:
        prof.disable()
    h = hashlib.blake2b(digest_size=12)
    for k in sorted(region.boxes):
        h.update(k.encode())
        h.update(np.ascontiguousarray(region.boxes[k]).tobytes())
    print(json.dumps({"case": system.name, "K": names, "cpu_s": round(cpu, 2), "boxes": region.n_boxes,
                      "digest": h.hexdigest(), "record": region.proof.digest(), "stats": region.evidence["stats"]}))
    if a.out:
        np.savez(a.out, **{k: np.asarray(v) for k, v in region.boxes.items()})
    if prof is not None:
        import pstats
        pstats.Stats(prof).sort_stats("cumulative").print_stats(40)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
