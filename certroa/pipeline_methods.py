"""The four methods of `certroa run`, each an adapter from `PipelineConfig` to one stage's public API.

    lqr        quadratic V from the linearisation, largest verified level   (certroa.certificates, issue 4)
    quadratic  optimised quadratic V (SDP), largest verified level          (certroa.certificates, issue 4)
    neural     neural Lyapunov V, verified base ROA (paper's Lipschitz)     (certroa.certificates.neural, issue 5)
    proposed   GP + UGFS expansion of the best verified certificate, LCB readout (certroa.active, issue 6)

Every adapter has the signature `(system, config, context) -> MethodOutput` (see `pipeline_stages`).
"""

from __future__ import annotations

import sys

import numpy as np
from tqdm.auto import tqdm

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


def _quadratic_output(region, variant: str, settings: dict) -> MethodOutput:
    region.name = variant
    ev = region.evidence
    summary = {"level": ev.get("level"), "variant": ev.get("method")}
    return MethodOutput(region=region, summary=summary, settings=settings)


def _certificate_settings(system, config):
    CertificateSettings = require("certroa.certificates", "CertificateSettings", "the verifier, issue 4")
    return CertificateSettings.for_system(system, **config.stage_overrides("certificate",
                                                                          known_fields(CertificateSettings)))


def _certify(system, P, st, method: str):
    certify_quadratic = require("certroa.certificates", "certify_quadratic", "verifier, issue 4")
    return certify_quadratic(system, P, method=method, settings=st.verifier(), rel_tol=st.rel_tol,
                             bracket_samples=st.bracket_samples, seed=st.seed, max_calls=st.max_calls)


def run_lqr(system, config, context) -> MethodOutput:
    """LQR baseline: `A^T P + P A = -I` (python-control `lyap`), largest verified level of `x^T P x`."""
    lqr_matrix = require("certroa.certificates", "lqr_matrix", "LQR baseline, issue 4")
    st = _certificate_settings(system, config)
    region = _certify(system, lqr_matrix(system, "lyap"), st, "lqr (lyap, Q = I)")
    return _quadratic_output(region, "lqr", {"variant": "lyap", "Q": "identity", **st.as_dict()})


def run_quadratic(system, config, context) -> MethodOutput:
    """Optimised quadratic: P from sampled SDP rounds (cvxpy + clarabel) started at the LQR P, then verified."""
    lqr_matrix = require("certroa.certificates", "lqr_matrix", "LQR baseline, issue 4")
    optimise_quadratic = require("certroa.certificates", "optimise_quadratic", "quadratic baseline, issue 4")
    st = _certificate_settings(system, config)
    P, hist = optimise_quadratic(system, lqr_matrix(system, "lyap"), seed=st.seed, rounds=st.sdp_rounds)
    region = _certify(system, P, st, "optimised quadratic (sampled SDP)")
    return _quadratic_output(region, "quadratic", {"rounds": len(hist), **st.as_dict()})


def run_neural(system, config, context) -> MethodOutput:
    certify_neural = require("certroa.certificates.neural", "certify_neural", "neural certificate, issue 5")
    NeuralSettings = require("certroa.certificates.neural", "NeuralSettings", "neural certificate, issue 5")
    overrides = config.stage_overrides("neural", known_fields(NeuralSettings))
    st = NeuralSettings.for_system(system, **overrides)
    # warm start from a verified quadratic certificate of this run (paper: from the quadratic V); which one
    # is the setting `warm_start` (optimised by default)
    q = context["regions"].get(st.warm_start)
    P = getattr(q, "P", None) if q is not None and q.kind == "verified" else None
    # the quadratic stage already proved the largest level of x^T P x: reuse it as the exclusion set
    # instead of letting certify_neural certify the same set a second time
    exclude = q if P is not None and st.exclusion == "quadratic" else None
    region = certify_neural(system, P=P, exclude=exclude, progress=config.progress, **overrides)
    region.name = "neural"
    ev = region.evidence
    summary = {k: ev[k] for k in ("level", "c_star", "R", "cells") if k in ev}
    summary["warm_start"] = st.warm_start if P is not None else "lyapunov(A)"
    return MethodOutput(region=region, summary=summary, settings=_settings_dict(st))


def choose_core(system, regions: dict, seed: int = 0, samples: int = 5_000):
    """The verified core the expansion grows from: the verified region (among `CORE_ORDER`) with the largest mean
    slice ROA size (a quick Monte Carlo with `samples` per slice; evaluation only, no oracle call), else the
    foundation's verified SEP ellipsoid.  Returns `(name, region)`."""
    from certroa.evaluation import evaluate_region, slices_of

    cands = [(m, regions[m]) for m in CORE_ORDER if m in regions and regions[m].kind == "verified"]
    if not cands:
        from certroa.certificates import sep_neighbourhood

        return "sep_neighbourhood", sep_neighbourhood(system)
    sizes = [evaluate_region(r, slices_of(system), samples, seed)["mean_pct"] for _, r in cands]
    return cands[int(np.argmax(sizes))]


def _query_bar(system, st, config):
    """`(callback, bar)`: a tqdm bar over the query budget, updated after every expansion round."""
    bar = tqdm(total=int(st.budget), desc=f"{system.name}: expansion queries", leave=False, file=sys.stderr,
               disable=not config.progress)

    def update(row):
        bar.n = int(row["queries_used"])
        post = {"round": row["round"], "points": row["points"]}
        if row.get("roa_mean") is not None:
            post["roa_%"] = round(row["roa_mean"], 1)
        bar.set_postfix(post)
        bar.refresh()
    return update, bar


def run_proposed(system, config, context) -> MethodOutput:
    expand = require("certroa.active", "expand", "GP expansion, issue 6")
    ExpansionSettings = require("certroa.active", "ExpansionSettings", "GP expansion, issue 6")
    core_name, core = choose_core(system, context["regions"], seed=int(config.seed))
    st = ExpansionSettings.from_system(system, **config.stage_overrides("expansion", known_fields(ExpansionSettings)))
    update, bar = _query_bar(system, st, config)
    try:
        res = expand(system, core, context["oracle"], st, progress=update)
    finally:
        bar.close()
    region = res.readout
    region.name = "proposed"
    summary = {"core": core_name, "stop_reason": res.stop_reason, "rounds": len(res.history) - 1,
               "hyperparameters": {k: v for k, v in region.evidence.get("hyperparameters", {}).items()
                                   if isinstance(v, (int, float))}}
    return MethodOutput(region=region, queries=int(res.queries), history=_history_rows(res.history),
                        summary=summary, settings=res.settings,
                        artifacts={"posterior": region.posterior, "queries": res.queried})


METHOD_IMPLS = {"lqr": run_lqr, "quadratic": run_quadratic, "neural": run_neural, "proposed": run_proposed}
