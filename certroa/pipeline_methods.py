"""The four methods of `certroa run`, each an adapter from `PipelineConfig` to one stage's public API.

    lqr        quadratic V from the linearisation, largest verified level   (certroa.certificates, issue 4)
    quadratic  optimised quadratic V (SDP), largest verified level          (certroa.certificates, issue 4)
    neural     neural Lyapunov V, verified base ROA (paper's Lipschitz)     (certroa.certificates.neural, issue 5)
    proposed   GP + UGFS expansion of the best verified certificate, LCB readout (certroa.active, issue 6)

Every adapter has the signature `(system, config, context) -> MethodOutput` (see `pipeline_stages`).
"""

from __future__ import annotations

from certroa.pipeline_stages import MethodOutput, _settings_dict, known_fields, require

#: verified cores the expansion may grow from, best first
CORE_ORDER = ("neural", "quadratic", "lqr")


def _history_rows(history: list[dict]) -> list[dict]:
    """Per-round records without wall times (results.json must not change between equal runs)."""
    keep = ("round", "labels", "inherited", "points", "outputscale", "lengthscale", "max_J", "candidates")
    rows = []
    for h in history:
        # rounds between `history_every` carry no ROA size (None)
        mean = h.get("roa_mean")
        row = {"queries": int(h["queries_used"]), "mean_pct": None if mean is None else float(mean),
               "slices_pct": [float(v) for v in (h.get("roa_percent") or [])]}
        row.update({k: h[k] for k in keep if k in h})
        rows.append(row)
    return rows


def _certificate(fn_module: str, fn_name: str, issue: str, system, config, stage: str, settings_cls=None):
    fn = require(fn_module, fn_name, issue)
    kwargs = {}
    if settings_cls is not None:
        kwargs["settings"] = settings_cls.for_system(system, **config.stage_overrides(stage, known_fields(
            settings_cls)))
    cert = fn(system, **kwargs)
    region = cert.region if hasattr(cert, "region") else cert
    summary = {k: v for k, v in (getattr(region, "evidence", {}) or {}).items()
               if k in ("level", "variant", "verdict", "R", "c_star") and not isinstance(v, (dict, list))}
    st = _settings_dict(kwargs["settings"]) if "settings" in kwargs else {}
    return MethodOutput(region=region, summary=summary, settings=st)


def run_lqr(system, config, context) -> MethodOutput:
    return _certificate("certroa.certificates", "lqr_certificate", "quadratic certificates, issue 4", system,
                        config, "quadratic")


def run_quadratic(system, config, context) -> MethodOutput:
    return _certificate("certroa.certificates", "optimised_quadratic_certificate", "quadratic certificates, issue 4",
                        system, config, "quadratic")


def run_neural(system, config, context) -> MethodOutput:
    certify_neural = require("certroa.certificates.neural", "certify_neural", "neural certificate, issue 5")
    NeuralSettings = require("certroa.certificates.neural", "NeuralSettings", "neural certificate, issue 5")
    overrides = config.stage_overrides("neural", known_fields(NeuralSettings))
    st = NeuralSettings.for_system(system, **overrides)
    # warm start from the optimised quadratic certificate when it verified (paper: from the quadratic V)
    q = context["regions"].get("quadratic")
    P = getattr(q, "P", None) if q is not None and q.kind == "verified" else None
    region = certify_neural(system, P=P, progress=config.progress, **overrides)
    region.name = "neural"
    ev = region.evidence
    summary = {k: ev[k] for k in ("level", "c_star", "R", "cells") if k in ev}
    summary["warm_start"] = "quadratic" if P is not None else "lyapunov(A)"
    return MethodOutput(region=region, summary=summary, settings=_settings_dict(st))


def run_proposed(system, config, context) -> MethodOutput:
    expand = require("certroa.active", "expand", "GP expansion, issue 6")
    ExpansionSettings = require("certroa.active", "ExpansionSettings", "GP expansion, issue 6")
    core_name = next((m for m in CORE_ORDER if m in context["regions"]
                      and context["regions"][m].kind == "verified"), None)
    if core_name is None:
        # no certificate ran (or none verified): grow from the foundation's verified SEP ellipsoid
        from certroa.certificates import sep_neighbourhood

        core, core_name = sep_neighbourhood(system), "sep_neighbourhood"
    else:
        core = context["regions"][core_name]
    st = ExpansionSettings.from_system(system, **config.stage_overrides("expansion", known_fields(ExpansionSettings)))
    res = expand(system, core, context["oracle"], st)
    region = res.readout
    region.name = "proposed"
    summary = {"core": core_name, "stop_reason": res.stop_reason, "rounds": len(res.history) - 1,
               "hyperparameters": {k: v for k, v in region.evidence.get("hyperparameters", {}).items()
                                   if isinstance(v, (int, float))}}
    return MethodOutput(region=region, queries=int(res.queries), history=_history_rows(res.history),
                        summary=summary, settings=res.settings,
                        artifacts={"posterior": region.posterior, "queries": res.queried})


METHOD_IMPLS = {"lqr": run_lqr, "quadratic": run_quadratic, "neural": run_neural, "proposed": run_proposed}
