"""A stored run made in seconds: stand-in methods (one of them unproven, one a real LCB readout on a GP fitted to a
disc) and a stand-in oracle (stable iff ||x|| < TRUE_R), through the real `run_pipeline`.  Used by the figure,
table and export tests, which read the run back from disk."""

import numpy as np

import certroa
from certroa.active.posterior import GPPosterior
from certroa.active.readout import LCBReadout, certify_slice
from certroa.oracle import FunctionOracle, OracleSettings
from certroa.pipeline import MethodOutput, PipelineConfig, run_pipeline
from certroa.regions import QuadraticSublevel

TRUE_R = 0.7


def disc_oracle(n: int):
    return FunctionOracle(lambda x: int(np.linalg.norm(x) < TRUE_R), n, OracleSettings(t_max=10.0),
                          chunk_size=100_000)


def readout(system, core, points: int = 120, seed: int = 0) -> LCBReadout:
    """A real LCB readout (GP on disc labels, certified rasters on every slice of `system`)."""
    rng = np.random.default_rng(seed)
    w = system.evaluation.window
    X = rng.uniform(-w, w, (points, system.n))
    y = (np.linalg.norm(X, axis=1) < TRUE_R).astype(float)
    post = GPPosterior.from_data(X, y, outputscale=0.5, lengthscale=0.35, alpha=1e-3)
    pairs = list(system.evaluation.slices)
    rasters = np.stack([certify_slice(post, core, p, w, 1.0, 0.5, base=8, depth=2) for p in pairs])
    return LCBReadout(post, core, pairs, rasters, w, 1.0, 0.5, max_depth=6, name="proposed")


def impls():
    def lqr(system, config, context):
        return MethodOutput(QuadraticSublevel(np.eye(system.n), 0.05, name="lqr"), summary={"level": 0.05})

    def neural(system, config, context):  # a certificate the verifier did not prove
        return MethodOutput(QuadraticSublevel(np.eye(system.n), 0.2, name="neural", kind="reference",
                                              status="inconclusive"))

    def proposed(system, config, context):
        region = readout(system, context["regions"]["lqr"])
        hist = [{"queries": q, "mean_pct": 10.0 + q / 10} for q in (0, 10, 20)]
        return MethodOutput(region, queries=20, history=hist, summary={"core": "lqr"},
                            settings=config.settings.expansion.to_dict(),
                            artifacts={"posterior": region.posterior, "queries": region.posterior.X[:20]})

    return {"lqr": lqr, "neural": neural, "proposed": proposed}


def make_run(case: str, out, truth: bool = True, smoke: bool = True, figures: bool = False) -> dict:
    system = certroa.load_case(case)
    config = PipelineConfig.build(system, methods="lqr,neural,proposed", samples=2000, grid=0, box_samples=500,
                                  truth=truth, truth_grid=25, truth_box=200, figure_grid=41, progress=False,
                                  figures=figures, smoke=smoke, budget=20)
    return run_pipeline(system, out, config, impls=impls(), oracle=disc_oracle(system.n))
