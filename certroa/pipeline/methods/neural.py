"""The neural method of `certroa run`: a neural Lyapunov V, trained and verified (`certify_neural`)."""

from __future__ import annotations

from certroa.certificates.budget import unaffordable
from certroa.certificates.neural import certify_neural
from certroa.pipeline.methods.output import MethodOutput, MethodSkipped
from certroa.pipeline.methods.trust import trusted
from certroa.settings import VerifierSettings


def run_neural(system, config, context) -> MethodOutput:
    """Neural certificate warm-started from (and excluding) a verified quadratic certificate of this run."""
    st = config.settings.neural
    # affordable only where its verifier can finish (the same cells as `certify_neural`'s calls): no training
    # at a dimension where nothing trained could be proven
    why = unaffordable(system.n, VerifierSettings(max_cells=st.verify_max_cells), "the neural certificate")
    if why:
        raise MethodSkipped(why)
    # warm start from a verified quadratic certificate of this run (paper: from the quadratic V); which one
    # is the setting `warm_start` (optimised by default)
    q = context["regions"].get(st.warm_start)
    P = getattr(q, "P", None) if q is not None and trusted(q, system) else None
    # the quadratic stage already proved the largest level of x^T P x: reuse it as the exclusion set
    # instead of letting certify_neural certify the same set a second time
    exclude = q if P is not None and st.exclusion == "quadratic" else None
    region = certify_neural(system, settings=st, P=P, exclude=exclude, progress=config.run.progress,
                            executor=context.get("executor"))
    region.name = "neural"
    ev = region.evidence
    summary = {k: ev[k] for k in ("level", "c_star", "R", "cells") if k in ev}
    summary["warm_start"] = st.warm_start if P is not None else "lyapunov(A)"
    return MethodOutput(region=region, summary=summary, settings=st.resolve(system).to_dict())
