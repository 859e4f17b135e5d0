"""CPU s, verifier calls and level of the lqr and quadratic stages as `pipeline/methods/quadratic.py` runs them.

    nice python benchmarks/flow_quadratic_levels.py case3 1 /tmp/q3new    # refine=True (the tight bracket, default)
    nice python benchmarks/flow_quadratic_levels.py case3 0 /tmp/q3old    # refine=False (the sampled bracket only)

Writes OUT.json and the regions OUT_lqr.npz, OUT_quadratic.npz (usable as flow targets: benchmarks/flow.py --K).
"""
import json
import sys
import time

import certroa
from certroa.certificates import certify_quadratic, lqr_matrix, optimise_quadratic
from certroa.settings import CertificateSettings

case, refine, out = sys.argv[1], sys.argv[2] == "1", sys.argv[3]
s = certroa.load_case(case)
st = CertificateSettings.from_system(s)
res = {}
for name in ("lqr", "quadratic"):
    t = time.process_time()
    P = lqr_matrix(s, "lyap")
    if name == "quadratic":
        P, _ = optimise_quadratic(s, P, seed=st.seed, rounds=st.sdp_rounds)
    r = certify_quadratic(s, P, method=name, settings=st, refine=refine)
    cpu = time.process_time() - t
    res[name] = {"cpu": cpu, "level": r.c, "history": r.evidence["history"], "c_upper": r.evidence["search"]["c_upper"]}
    print(name, res[name], flush=True)
    r.save(f"{out}_{name}.npz")
json.dump(res, open(out + ".json", "w"), indent=1)
