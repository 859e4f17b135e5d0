"""The methods of `certroa run`, one adapter module each, registered by plain imports.

    lqr        quadratic V from the linearisation, largest verified level   (certroa.certificates)
    quadratic  optimised quadratic V (SDP), largest verified level          (certroa.certificates)
    sos        SOS Lyapunov polynomial (SDP proposal), proven by the verifier (certroa.certificates.sos)
    neural     neural Lyapunov V, verified base ROA                         (certroa.certificates.neural)
    flow       boxes proven by validated integration into the union K of the above (certroa.certificates.flow)
    proposed   GP + UGFS expansion of the best verified certificate, LCB readout (certroa.active)

Every adapter has the signature `run(system, config, context) -> MethodOutput`; one that cannot finish on this
system raises `MethodSkipped(reason)` before it spends anything (status `skipped`).  `context["executor"]` is the
run's `concurrent.futures.Executor` (None: serial) for any stage that batches work.  A new method is one module
here and one line in `METHOD_IMPLS`.
"""

from certroa.pipeline.methods.flow import proven_share, run_flow
from certroa.pipeline.methods.neural import run_neural
from certroa.pipeline.methods.output import MethodOutput, MethodSkipped
from certroa.pipeline.methods.proposed import CORE_ORDER, choose_core, run_proposed
from certroa.pipeline.methods.quadratic import run_lqr, run_quadratic
from certroa.pipeline.methods.sos import run_sos

METHOD_IMPLS = {"lqr": run_lqr, "quadratic": run_quadratic, "sos": run_sos, "neural": run_neural, "flow": run_flow,
                "proposed": run_proposed}

__all__ = ["METHOD_IMPLS", "MethodOutput", "MethodSkipped", "CORE_ORDER", "choose_core", "run_lqr", "run_quadratic",
           "run_sos", "run_neural", "run_flow", "run_proposed", "proven_share"]
