"""The two quadratic methods of `certroa run`: LQR and optimised quadratic V, each at its largest verified level.

    lqr        `A^T P + P A = -I` (python-control `lyap`), largest verified level of `x^T P x`
    quadratic  P from sampled SDP rounds (cvxpy + clarabel) started at the LQR P, then verified
"""

from __future__ import annotations

from certroa.certificates import certify_quadratic, lqr_matrix, optimise_quadratic
from certroa.certificates.budget import unaffordable
from certroa.pipeline.methods.output import MethodOutput, MethodSkipped


def _output(region, variant: str, settings: dict) -> MethodOutput:
    region.name = variant
    ev = region.evidence
    summary = {"level": ev.get("level"), "variant": ev.get("method")}
    return MethodOutput(region=region, summary=summary, settings=settings)


def _require_affordable(system, st, what: str) -> None:
    """MethodSkipped when no verifier call of this stage can finish at the system's dimension (`budget.py`)."""
    why = unaffordable(system.n, st.verifier(), what)
    if why:
        raise MethodSkipped(why)


def run_lqr(system, config, context) -> MethodOutput:
    """LQR baseline: `A^T P + P A = -I` (python-control `lyap`), largest verified level of `x^T P x`."""
    st = config.settings.certificate
    _require_affordable(system, st, "the LQR certificate")
    region = certify_quadratic(system, lqr_matrix(system, "lyap"), method="lqr (lyap, Q = I)", settings=st,
                               executor=context.get("executor"))
    return _output(region, "lqr", {"variant": "lyap", "Q": "identity", **st.to_dict()})


def run_quadratic(system, config, context) -> MethodOutput:
    """Optimised quadratic: P from sampled SDP rounds (cvxpy + clarabel) started at the LQR P, then verified."""
    st = config.settings.certificate
    _require_affordable(system, st, "the optimised quadratic certificate")  # before the SDP: nothing to prove it
    P, hist = optimise_quadratic(system, lqr_matrix(system, "lyap"), seed=st.seed, rounds=st.sdp_rounds)
    region = certify_quadratic(system, P, method="optimised quadratic (sampled SDP)", settings=st,
                               executor=context.get("executor"))
    return _output(region, "quadratic", {"rounds": len(hist), **st.to_dict()})
