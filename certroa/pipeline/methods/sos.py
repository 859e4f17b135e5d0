"""The SOS method of `certroa run`: a sum-of-squares Lyapunov polynomial proposed by the SDP (exact trigonometric
recasting, expanding interior), then proven on the original field by the shared verifier (`certify_sos`)."""

from __future__ import annotations

from certroa.certificates.sos import certify_sos
from certroa.pipeline.methods.output import MethodOutput


def run_sos(system, config, context) -> MethodOutput:
    """SOS baseline with the system's `[sos]` settings (degree and verifier budget by the state dimension when the
    case file does not set them, `SOSSettings.resolved`)."""
    st = config.settings.sos.resolved(system.n)
    region = certify_sos(system, settings=st, progress=config.run.progress)
    region.name = "sos"
    ev = region.evidence
    sos = ev.get("sos", {})
    summary = {"level": float(region.c), "degree": sos.get("degree"), "sos_status": sos.get("status"),
               "largest_gram": (sos.get("sizes") or {}).get("largest_gram"), "sdp_solves": sos.get("sdp_solves"),
               "sdp_cpu_s": sos.get("sdp_cpu_s"), "verify_cpu_s": ev.get("verify_cpu_s")}
    return MethodOutput(region=region, summary=summary, settings=st.to_dict())
