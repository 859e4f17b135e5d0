"""The two quadratic methods of `certroa run`: LQR and optimised quadratic V, each at its largest verified level.

    lqr        `A^T P + P A = -I` (python-control `lyap`), largest verified level of `x^T P x`
    quadratic  P from sampled SDP rounds (cvxpy + clarabel) started at the LQR P, then verified
"""

from __future__ import annotations

from dataclasses import fields

from certroa.certificates import CertificateSettings, certify_quadratic, lqr_matrix, optimise_quadratic
from certroa.pipeline.methods.output import MethodOutput


def _output(region, variant: str, settings: dict) -> MethodOutput:
    region.name = variant
    ev = region.evidence
    summary = {"level": ev.get("level"), "variant": ev.get("method")}
    return MethodOutput(region=region, summary=summary, settings=settings)


def _settings(system, config) -> CertificateSettings:
    known = {f.name for f in fields(CertificateSettings)}
    return CertificateSettings.for_system(system, **config.stage_overrides("certificate", known))


def _certify(system, P, st: CertificateSettings, method: str):
    return certify_quadratic(system, P, method=method, settings=st.verifier(), rel_tol=st.rel_tol,
                             bracket_samples=st.bracket_samples, seed=st.seed, max_calls=st.max_calls)


def run_lqr(system, config, context) -> MethodOutput:
    """LQR baseline: `A^T P + P A = -I` (python-control `lyap`), largest verified level of `x^T P x`."""
    st = _settings(system, config)
    region = _certify(system, lqr_matrix(system, "lyap"), st, "lqr (lyap, Q = I)")
    return _output(region, "lqr", {"variant": "lyap", "Q": "identity", **st.as_dict()})


def run_quadratic(system, config, context) -> MethodOutput:
    """Optimised quadratic: P from sampled SDP rounds (cvxpy + clarabel) started at the LQR P, then verified."""
    st = _settings(system, config)
    P, hist = optimise_quadratic(system, lqr_matrix(system, "lyap"), seed=st.seed, rounds=st.sdp_rounds)
    region = _certify(system, P, st, "optimised quadratic (sampled SDP)")
    return _output(region, "quadratic", {"rounds": len(hist), **st.as_dict()})
