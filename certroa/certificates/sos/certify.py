"""Entry point: `certify_sos(system, degree=4)`: the SOS step proposes V, the shared sound verifier proves it.

    region = certify_sos(system, degree=4)                 # ExpressionSublevel, kind verified only if proven
    region.evidence["sos"]                                 # recasting, program sizes, SOS history, solve times

1. Recast the field exactly into a polynomial one (`recast.py`; polynomial fields unchanged).
2. Propose V(z) by the expanding-interior iteration (`lyapunov.py`; cvxpy + clarabel), started from the lifted
   Lyapunov quadratic of the linearisation, with the shape `p = lift(|x|^2 / w^2)` (w the evaluation window).
   A program whose largest Gram block exceeds `max_gram` is not solved; its sizes are reported instead.
3. Substitute `z = (sin(theta), 1 - cos(theta), y_rest)`, `theta, y = T x`, into V: a CasADi expression of the
   ORIGINAL state, periodic in the angles, so `{V <= c}` has copies around the 2 pi-shifted SEPs.  It is proven on
   the original trigonometric field by `certroa.verify` (`ExpressionCandidate`, the shared verifier) on a domain
   box D around the SEP's component (sampled extent of `{V <= L}`, `L` in `box_levels` times the SOS level,
   grown by `box_margin`); the verifier proves `V > c` on D's faces, so the sampled box is never trusted.
   The SOS certificate itself is never trusted: only the verifier's verdict makes the region `verified`.
"""

from __future__ import annotations

import time
from dataclasses import replace

import casadi as ca
import numpy as np

from certroa.certificates.expression import ExpressionCandidate, ExpressionSettings, verify_expression
from certroa.certificates.expression.region import ExpressionSublevel
from certroa.certificates.sep_neighbourhood import lyapunov_matrix
from certroa.certificates.sos.lyapunov import SOSResult, program_sizes, sos_lyapunov
from certroa.certificates.sos.poly import Poly
from certroa.certificates.sos.recast import Recast, recast
from certroa.settings.sos import SOSSettings


def poly_to_casadi(V: Poly, z) -> ca.SX:
    """`sum_t c_t z^E_t` as an SX expression of the `(k, 1)` SX z (monomials built once, shared)."""
    cache = {tuple([0] * V.k): ca.SX(1.0)}

    def mono(e):
        e = tuple(int(v) for v in e)
        if e not in cache:
            i = max(j for j in range(len(e)) if e[j] > 0)
            prev = list(e)
            prev[i] -= 1
            cache[e] = mono(prev) * z[i]
        return cache[e]

    out = ca.SX(0.0)
    for e, c in zip(V.E, V.c, strict=True):
        out = out + float(c) * mono(e)
    return out


def propose_sos(system, s: SOSSettings, progress: bool = False) -> tuple[Recast, SOSResult, Poly, Poly]:
    """Steps 1-2: `(recast, result, V0, p)`."""
    s = s.resolved(system.n)
    R = recast(system)
    Tinv = np.linalg.inv(R.T)
    P_x = lyapunov_matrix(system.A, np.eye(system.n))
    V0 = R.lift(Tinv.T @ P_x @ Tinv)
    w = system.evaluation.window
    p = R.lift(Tinv.T @ Tinv / w**2)
    rng = np.random.default_rng(s.seed)  # bisection brackets: uniform samples, and rays at log-uniform radii (the
    X = rng.uniform(-3 * w, 3 * w, (10_000, system.n))  # small-scale limits in 6-D are missed by the uniform ones)
    d = rng.standard_normal((10_000, system.n))
    d *= (w * 10 ** rng.uniform(-3, np.log10(3), 10_000) / np.linalg.norm(d, axis=1))[:, None]
    X = np.vstack([X, d])
    Z = R.z_numpy(X)
    res = SOSResult(None, 0.0, program_sizes(R, s.degree))
    if res.sizes["largest_gram"] > s.max_gram:  # report the sizes, run nothing
        res.status = "too_large"
        return R, res, V0, p
    start, per_degree = V0, []
    for d in (range(2, s.degree + 1, 2) if s.warm_start else [s.degree]):
        out = sos_lyapunov(R, start, p, replace(s, degree=d), Z, progress=progress)
        per_degree.append({"degree": d, "status": out.status, "beta": out.beta, "history": out.history,
                           "sdp_solves": out.solves, "sdp_s": out.solve_s, "sdp_cpu_s": out.solve_cpu_s})
        res.solves, res.solve_s, res.solve_cpu_s = (res.solves + out.solves, res.solve_s + out.solve_s,
                                                    res.solve_cpu_s + out.solve_cpu_s)
        if out.V is not None:
            start = out.V
        if d == s.degree:
            res.V, res.beta, res.status = out.V, out.beta, out.status
    res.history = per_degree
    return R, res, V0, p


def extent_box(cand, c: float, reach: float, rng, margin: float, dirs: int = 3000, steps: int = 300):
    """A box around the sampled extent of the SEP's component of `{V <= c}` (rays from 0 until `V > c`), times
    `margin`; a search aid only (the verifier proves `V > c` on its faces)."""
    n = cand.n
    d = rng.standard_normal((dirs, n))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d = np.vstack([d, np.eye(n), -np.eye(n)])
    t = np.linspace(0.0, reach, steps + 1)[1:]
    v = cand.value((d[:, None, :] * t[None, :, None]).reshape(-1, n)).reshape(d.shape[0], steps)
    out = v > c
    first = np.where(out.any(1), out.argmax(1), steps - 1)
    ext = np.max(np.abs(d * t[first][:, None]), axis=0) * margin
    return -ext, ext


def face_min(cand, box, rng, m: int = 20_000) -> float:
    """Sampled `min V` on the faces of the box (levels near it are limited by the face check)."""
    lo, hi = box
    F = rng.uniform(lo, hi, (m, lo.size))
    axis, side = rng.integers(0, lo.size, m), rng.integers(0, 2, m)
    F[np.arange(m), axis] = np.where(side == 1, hi[axis], lo[axis])
    return float(cand.value(F).min())


def certify_sos(system, degree: int | None = None, settings: SOSSettings | None = None, progress: bool = False):
    """SOS proposal + sound verification (module docstring); returns an `ExpressionSublevel`.

    Kind `verified` only when the verifier proved a level; else kind `reference` with status `inconclusive` /
    `refuted` (or level 0 when no SOS proposal was made, e.g. a program too large: see `evidence["sos"]`).
    """
    s = settings or SOSSettings.from_system(system)
    if degree is not None:
        s = replace(s, degree=int(degree))
    s = s.resolved(system.n)
    t0, p0 = time.perf_counter(), time.process_time()
    R, res, V0, _ = propose_sos(system, s, progress)
    sos_info = {"degree": s.degree, "status": res.status, "beta": res.beta, "sizes": res.sizes,
                "history": res.history, "sdp_solves": res.solves, "sdp_s": res.solve_s, "sdp_cpu_s": res.solve_cpu_s,
                "recast": {"angles": R.p, "variables": R.names, "T": R.T.tolist()}, "settings": s.to_dict()}
    x = system.x_sym
    name = f"{system.name}_sos{s.degree}"
    if res.V is None:
        w = system.evaluation.window * np.ones(system.n)
        ev = {"method": "sos", "sos": sos_info, "reason": f"no SOS proposal ({res.status})"}
        return ExpressionSublevel(poly_to_casadi(V0, R.z_of_x(x)), x, 0.0, -w, w, name=name, kind="reference",
                                  status="inconclusive", evidence=ev)
    sos_info["V"] = {"E": res.V.E.tolist(), "c": res.V.c.tolist()}
    vsys, E, M = verification_frame(system, R)
    Rv = Recast(R.n, R.p, np.eye(R.n), R.F, R.names)  # z of the verification coordinates y (= T x)
    cand = ExpressionCandidate(vsys, poly_to_casadi(res.V, Rv.z_of_x(vsys.x_sym)))
    es = ExpressionSettings(max_cells=s.verify_max_cells, rel_tol=s.verify_rel_tol, seed=s.seed)
    rng = np.random.default_rng(s.seed + 1)
    reach = 2 * np.pi * (1.0 if M is not None else max(1.0, float(np.linalg.norm(np.linalg.inv(R.T), 2))))
    best, attempts, t_v, c_v = None, [], time.perf_counter(), time.process_time()
    for L in s.box_levels:
        box = extent_box(cand, float(L), reach, rng, s.box_margin)
        out = verify_expression(vsys, cand, domain=box, settings=es, exclude=E, name=name, hint=1.0)
        attempts.append({"box_level": L, "half_width": box[1].tolist(), "status": out.status, "level": float(out.level),
                         "calls": len(out.history), "time_s": out.time_s})
        if best is None or (out.verified and (not best.verified or out.level > best.level)):
            best = out
        if not out.verified or out.level < 0.9 * face_min(cand, box, rng):  # not limited by this box's faces
            break
    result = best
    ev = dict(result.region.evidence)
    ev.update({"method": "sos (expanding interior, exact trigonometric recasting) + shared verifier on the "
                         "original field", "sos": sos_info, "box_attempts": attempts,
               "verify_s": time.perf_counter() - t_v, "verify_cpu_s": time.process_time() - c_v,
               "total_s": time.perf_counter() - t0, "total_cpu_s": time.process_time() - p0})
    reg = result.region
    if M is not None:
        ev["coordinates"] = {"x = M y, M": M.tolist(), "field_rel_error": vsys.meta["field_rel_error"]}
    return ExpressionSublevel(reg.expr, reg.x, reg.c, reg.lo, reg.hi, name=name, kind=reg.kind, status=reg.status,
                              evidence=ev, coords=M, proof=reg.proof)


def verification_frame(system, R: Recast):
    """`(system to verify on, its exclusion set, M or None)`.  With angle coordinates `y = T x` (T not the
    identity) the proof runs in y (`systems.transform.linear_change` with `x = M y`, `M = T^-1`, its field error
    accounted by the verifier): the 2 pi-periodic copies of `{V <= c}` then sit at `y_j = 2 pi k`, and a box in y
    around the SEP's component avoids them, where a box in x (a slanted set) reaches into them.  The exclusion
    is the x-SEP ellipsoid pushed to y (`push_exclusion`, shrunk to stay inside the exact image)."""
    from certroa.certificates.quadratic.coordinates import push_exclusion
    from certroa.certificates.sep_neighbourhood import sep_neighbourhood
    from certroa.systems.transform import linear_change

    E = sep_neighbourhood(system)
    if np.array_equal(R.T, np.eye(R.n)):
        return system, E, None
    M = np.linalg.inv(R.T)
    ysys = linear_change(system, M, name=f"{system.name}_angles")
    return ysys, push_exclusion(ysys, E), M
