"""CPU of one MLL hyperparameter fit (60 Adam steps, ARD) on a saved readout's inducing states, gpytorch's autograd
against the closed-form gradient (`certroa.active.mll_fit`), measured in one process (so the ratio is same-load).

    python benchmarks/expansion_fit_cost.py RUN_DIR/regions/proposed.npz CASE

Targets: the readout's posterior mean at its inducing states (a stand-in for the run's targets with the same
smoothness).  Prints one JSON line: CPU seconds and the fitted outputscale and length scales of each backend.
"""

import json
import sys
import time

import numpy as np
import torch

import certroa
from certroa.active.surrogate import GPSurrogate
from certroa.regions import load_region


def main() -> None:
    torch.set_num_threads(1)
    post = load_region(sys.argv[1]).posterior
    w = certroa.load_case(sys.argv[2]).evaluation.window
    Z = np.asarray(post.Z)
    y = post.mean(Z)
    out = {"points": list(Z.shape)}
    for backend in ("gpytorch", "closed_form"):
        gp = GPSurrogate(1e-4, (0.1 * w, 1.0 * w), (0.05, 4.0), fit_iters=60, ard=True, backend=backend)
        t = time.process_time()
        s2, ls, _, _ = gp._fit_hyper(Z, y)
        out[backend] = {"cpu": time.process_time() - t, "outputscale": s2, "lengthscales": [float(v) for v in ls]}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
