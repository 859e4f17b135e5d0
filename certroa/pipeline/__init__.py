"""The end-to-end run of `certroa run`: config, one adapter per method, results schema, report, figures.

    from certroa.pipeline import PipelineConfig, run_pipeline
    system = certroa.load_case("case1")
    doc = run_pipeline(system, "runs/case1", PipelineConfig.build(system, seed=0, truth=True))
"""

from certroa.pipeline.config import METHODS, PipelineConfig
from certroa.pipeline.methods import METHOD_IMPLS, MethodOutput
from certroa.pipeline.run import run_pipeline

__all__ = ["run_pipeline", "PipelineConfig", "METHODS", "METHOD_IMPLS", "MethodOutput"]
