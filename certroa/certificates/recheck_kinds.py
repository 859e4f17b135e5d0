"""The rechecks of the built-in proof kinds (`recheck.py` docstring): verifier / expression, sep_taylor, union,
linear_image.  Each is `fn(record, region, system, ctx) -> (status, reason)`."""

from __future__ import annotations

import casadi as ca
import numpy as np

from certroa.certificates.recheck import rebuilt, register_recheck, relabel, run, same, worst
from certroa.errors import ConfigError
from certroa.settings import VerifierSettings


def _candidate(cand: dict, region, system):
    """The Lyapunov candidate the claim names, or `(None, why)`."""
    from certroa.certificates.expression.candidate import ExpressionCandidate
    from certroa.certificates.neural.candidate import NeuralCandidate
    from certroa.certificates.quadratic.candidate import QuadraticCandidate

    kind = cand.get("type")
    if kind == "quadratic":
        return QuadraticCandidate(np.asarray(cand["P"], float)), ""
    if kind == "neural" and hasattr(region, "net"):  # the recorded cell bounds (records before them: affine)
        try:
            return NeuralCandidate(region.net, bounds=cand.get("bounds", "affine")), ""
        except ConfigError as exc:
            return None, f"the claim's neural cell bounds are unknown here: {exc}"
    if kind == "expression" and hasattr(region, "expr"):
        return ExpressionCandidate(system, ca.substitute(region.expr, region.x, system.x_sym)), ""
    return None, f"cannot rebuild a {kind} candidate from a {getattr(region, 'type_name', 'missing')} region"


def _verifier(record, region, system, ctx):
    from certroa.certificates.quadratic.coordinates import pull_back_quadratic
    from certroa.certificates.verifier import verify_level
    from certroa.systems.transform import linear_change

    claim = record.claim
    coords, vsys = claim["coordinates"], system
    if coords is not None:
        vsys = linear_change(system, np.asarray(coords["T"], float))
        if vsys.fingerprint != coords["system"]:
            return "inconclusive", "the coordinate change rebuilt here gives another system (round-off of T^-1)"
        ctx.systems[vsys.fingerprint] = vsys
    E = None
    if claim["exclusion"] is not None:
        E = rebuilt(claim["exclusion"]["state"], record.children[0])
        st, why = run(E.proof, E, vsys, ctx)
        if st != "verified":
            return st, f"the exclusion set: {why}"
        relabel(E)
    cand, why = _candidate(claim["candidate"], region, vsys)
    if cand is None:
        return "inconclusive", why
    if cand.identity()["digest"] != claim["candidate"]["digest"]:
        return "refuted", "the candidate rebuilt from the region is not the one the claim names"
    dom = claim["domain"]
    domain = None if dom["contains_sublevel"] else (np.asarray(dom["lo"], float), np.asarray(dom["hi"], float))
    settings = VerifierSettings(**{k: v for k, v in record.details["settings"].items()})
    v = verify_level(vsys, cand, claim["level"], exclude=E, domain=domain, settings=settings)
    if not v.proven:
        return ("refuted" if v.status == "refuted" else "inconclusive"), f"verifier: {v.reason}"
    if v.domain["contains_sublevel"] != dom["contains_sublevel"]:
        return "inconclusive", "the candidate's box around {V <= c} recomputed here differs from the recorded one"
    if coords is not None and getattr(region, "type_name", None) == "quadratic_sublevel":
        Px, cx = pull_back_quadratic(vsys, np.asarray(claim["candidate"]["P"], float), claim["level"])
        if not (same(Px, region.P) and cx == region.c):
            return "inconclusive", "the ellipsoid pulled back to x here differs (round-off) from the region's"
    return "verified", f"verifier: {v.reason} ({v.n_cells} cells)"


def _sep_taylor(record, region, system, ctx):
    from certroa.certificates.sep_neighbourhood import inscribed_level, radius_bound, taylor_margin

    claim = record.claim
    k = taylor_margin(system, np.asarray(region.P, float))
    r = float(claim["radius"])
    b2, r_star = radius_bound(system, k, r)
    if not r_star >= r:
        return "inconclusive", f"the Taylor bound recomputed here (B2 = {b2:.6g}) gives r* = {r_star:.6g} < {r:.6g}"
    c0 = inscribed_level(k, r)
    if not (region.c <= c0 and region.c > k["p_norm"] * k["r_eq"] ** 2):
        return "inconclusive", f"the inscribed level recomputed here is {c0!r}, the region's {region.c!r}"
    return "verified", f"Taylor bound: radius {r:.6g} <= r* = {r_star:.6g}, level within {c0:.6g}"


def _union(record, region, system, ctx):
    return worst(run(child, member, system, ctx) for child, member in zip(record.children, region.members,
                                                                          strict=True))


def _linear_image(record, region, system, ctx):
    from certroa.certificates.quadratic.coordinates import pushed_quadratic

    claim = record.claim
    parent = ctx.systems.get(claim["source_system"])
    if parent is None:
        return "inconclusive", "the source set's system is not known here"
    src = rebuilt(claim["source"]["state"], record.children[0])
    st, why = run(src.proof, src, parent, ctx)
    if st != "verified":
        return st, f"the source set: {why}"
    Py, c = pushed_quadratic(claim["T"], src.P, src.c)
    if not (same(Py, region.P) and c == region.c):
        return "inconclusive", "the pushed ellipsoid recomputed here differs (round-off) from the recorded one"
    return "verified", "source re-proven, image recomputed"


register_recheck("verifier", _verifier)
register_recheck("expression", _verifier)
register_recheck("sep_taylor", _sep_taylor)
register_recheck("union", _union)
register_recheck("linear_image", _linear_image)
