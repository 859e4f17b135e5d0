"""SOS Lyapunov proposal by the expanding-interior V-s iteration (Jarvis-Wloszek et al. 2003/2005; Anghel,
Milano and Papachristodoulou, IEEE TCAS-I 2013, for the recast power-system model).

On the recast polynomial system `z' = F(z)` with the angle ideal I (`recast.py`), p(z) a fixed shape (the lifted
`|x|^2 / w^2`), `l1 = l2 = eps |z|^2`, all "in Sigma" meaning "a sum of squares modulo I" (`program.py`):

    V - l1                              in Sigma        (V positive definite on the variety)
    -((gamma - V) s8 + grad V . F + l2)  in Sigma        ({V <= gamma} \\ {0}: Vdot < 0)
    -((beta - p) s6 + (V - gamma))       in Sigma        ({p <= beta} inside {V <= gamma})
    s6, s8 in Sigma,  maximise beta.

Bilinear, so alternated: (a) V fixed: the largest gamma by bisection on the feasibility of the decrease constraint
(unknowns s8 and its SOS part); V is rescaled to level 1; (b) V fixed: the largest beta by bisection (unknowns s6);
(c) s6, s8 fixed: V and beta jointly, maximise beta (one SDP).  Start: `V0 = lift(P)`, P the Lyapunov matrix of the
linearisation (`A^T P + P A = -I`).  Degrees: `deg s8 = max(2, 2 ceil((deg F - 1) / 2))`, `deg s6 = deg V - 2`,
Gram bases = reduced monomials (s exponents 0/1) up to half the constraint's degree, without the constant where
the polynomial vanishes at 0.  The SOS level is only a proposal: `certify.py` proves V on the original field.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from certroa.certificates.sos.poly import LinPoly, Poly, monomials, reduce_ideal
from certroa.certificates.sos.program import SOSProgram
from certroa.certificates.sos.recast import Recast
from certroa.settings.sos import SOSSettings


@dataclass
class SOSResult:
    """The proposal: `V` (Poly in z, level 1), `beta`, sizes of the three programs, history, SDP times."""

    V: Poly | None
    beta: float
    sizes: dict
    history: list = field(default_factory=list)
    solve_s: float = 0.0
    solve_cpu_s: float = 0.0
    solves: int = 0
    status: str = "ok"  # ok | too_large | failed


class _Plan:
    """Degrees and Gram bases for a recast system and degree d."""

    def __init__(self, R: Recast, d: int):
        k, b = R.k, R.binary
        self.R, self.d = R, d
        deg_f = max(f.degree() for f in R.F)
        self.d8 = max(2, 2 * int(np.ceil((deg_f - 1) / 2)))
        self.d6 = d - 2
        dec = max(d + self.d8, d - 1 + deg_f)
        self.V_basis = monomials(k, d, 1, b)
        self.pos_basis = monomials(k, d // 2, 1, b)
        self.dec_basis = monomials(k, (dec + 1) // 2, 1, b)
        self.s8_basis = monomials(k, self.d8 // 2, 1, b)
        self.s6_basis = monomials(k, self.d6 // 2, 0, b)
        self.con_basis = monomials(k, d // 2, 0, b)
        z2 = Poly.zero(k)
        for i in range(k):
            z2 = z2 + Poly.var(k, i) * Poly.var(k, i)
        self.z2 = z2

    def lie(self, V):
        """`grad V . F` for a Poly or LinPoly V."""
        out = None
        for i, Fi in enumerate(self.R.F):
            term = V.diff(i).times(Fi) if isinstance(V, LinPoly) else V.diff(i) * Fi
            out = term if out is None else out + term
        return out

    def sizes(self) -> dict:
        g = lambda B: int(B.shape[0])  # noqa: E731
        tri = lambda b: b * (b + 1) // 2  # noqa: E731
        grams = {"positivity": g(self.pos_basis), "decrease": g(self.dec_basis), "s8": g(self.s8_basis),
                 "containment": g(self.con_basis), "s6": g(self.s6_basis)}
        v_step = g(self.V_basis) + 1 + tri(grams["positivity"]) + tri(grams["decrease"]) + tri(grams["containment"])
        return {"k": self.R.k, "p": self.R.p, "degree": self.d, "V_coefficients": g(self.V_basis),
                "gram": grams, "largest_gram": max(grams.values()), "V_step_unknowns": int(v_step)}


def _bisect(solve_at, hi: float, steps: int, lo: float | None = None):
    """Largest t in (0, hi] with `solve_at(t)` feasible, by `steps` solves: from a known-good `lo` (tried first)
    geometric bisection in `[lo, hi]`; else from `hi / 2` down by 10x until feasible, then bisection.
    Returns `(t, payload)` or `(0, None)`."""
    best = (0.0, None)
    t = 0.5 * hi if lo is None or not lo < hi else lo
    lo = 0.0
    for _ in range(steps):
        payload = solve_at(t)
        if payload is not None:
            lo, best = t, (t, payload)
        else:
            hi = t
        t = np.sqrt(lo * hi) if lo > 0 else t / 10
    return best


def _gamma_step(plan: _Plan, V: Poly, eps: float, hi: float, steps: int, clock, lo=None):
    """Largest gamma in (0, hi] with the decrease constraint feasible; `(gamma, s8)` or `(0, None)`."""
    Vdot = plan.lie(V)

    def at(g):
        prog = SOSProgram(plan.R.k, plan.R.pairs)
        s8 = prog.sos(plan.s8_basis)
        prog.require_sos(-(s8.times(Poly.const(plan.R.k, g) - V) + LinPoly.of(Vdot + plan.z2 * eps)), plan.dec_basis)
        _, x = clock(prog)
        return None if x is None else s8.value(x)
    return _bisect(at, hi, steps, lo)


def _beta_step(plan: _Plan, V: Poly, p: Poly, hi: float, steps: int, clock, lo=None):
    """Largest beta in (0, hi] with `{p <= beta}` inside `{V <= 1}`; `(beta, s6)` or `(0, None)`."""
    def at(b):
        prog = SOSProgram(plan.R.k, plan.R.pairs)
        s6 = prog.sos(plan.s6_basis)
        prog.require_sos(-(s6.times(Poly.const(plan.R.k, b) - p) + LinPoly.of(V - 1.0)), plan.con_basis)
        _, x = clock(prog)
        return None if x is None else s6.value(x)
    return _bisect(at, hi, steps, lo)


def _v_step(plan: _Plan, s6: Poly, s8: Poly, p: Poly, eps: float, clock):
    """s6, s8 fixed: V and beta jointly, maximise beta; `(beta, V)` or `(0, None)`."""
    k = plan.R.k
    prog = SOSProgram(k, plan.R.pairs)
    V = prog.free(plan.V_basis)
    beta = prog.scalar()
    prog.require_sos(V - plan.z2 * eps, plan.pos_basis)
    prog.require_sos(-(LinPoly.of(s8) - V.times(s8) + plan.lie(V) + plan.z2 * eps), plan.dec_basis)
    prog.require_sos(-(beta.times(s6) - LinPoly.of(p * s6) + V - Poly.const(k, 1.0)), plan.con_basis)
    status, x = clock(prog, maximise=beta, accept_inaccurate=True)
    if x is None:
        return 0.0, None
    return float(beta.value(x).c.sum()), reduce_ideal(V.value(x), plan.R.pairs)


def program_sizes(R: Recast, degree: int) -> dict:
    """Gram block sizes and unknowns of the three programs for degree `degree` (without building them)."""
    return _Plan(R, degree).sizes()


def sampled_limits(plan: _Plan, V: Poly, Z: np.ndarray, p: Poly | None) -> tuple[float, float]:
    """Search brackets from recast samples Z `(m, k)` (on the variety): the smallest V where `grad V . F >= 0`
    (gamma cannot exceed it) and the smallest p where `V > 1` (beta cannot exceed it).  Search bounds only."""
    v = V(Z)
    vdot = plan.lie(V)(Z)
    bad = (vdot >= 0) & (np.sum(Z * Z, 1) > 1e-6)
    g_hi = float(v[bad].min()) if bad.any() else 1e3 * float(np.median(v))
    b_hi = np.inf
    if p is not None:
        out = v > 1
        b_hi = float(p(Z[out]).min()) if out.any() else 1e3
    return g_hi, b_hi


def sos_lyapunov(R: Recast, V0: Poly, p: Poly, s: SOSSettings, Z: np.ndarray, progress: bool = False) -> SOSResult:
    """The V-s iteration from `V0` (module docstring); returns the best proposal (largest beta).

    Z: `(m, k)` recast samples (`Recast.z_numpy` of states) for the bisections' upper brackets."""
    plan = _Plan(R, s.degree)
    sizes = plan.sizes()
    res = SOSResult(None, 0.0, sizes)
    if sizes["largest_gram"] > s.max_gram:
        res.status = "too_large"
        return res

    def clock(prog, **kw):
        t, c = time.perf_counter(), time.process_time()
        out = prog.solve(**kw)
        res.solve_s += time.perf_counter() - t
        res.solve_cpu_s += time.process_time() - c
        res.solves += 1
        return out

    V, g_lo, b_lo = V0, None, None  # after a V step, level 1 and its beta are known to be feasible
    for it in range(s.iterations + 1):
        g_hi, _ = sampled_limits(plan, V, Z, None)
        gamma, s8 = _gamma_step(plan, V, s.eps, 2.0 * g_hi, s.bisection_steps, clock, g_lo)
        if s8 is None:
            res.history.append({"iteration": it, "gamma": 0.0, "note": "no decrease level found"})
            break
        V = V * (1.0 / gamma)  # level 1; s8 still certifies it (the decrease constraint divided by gamma)
        _, b_hi = sampled_limits(plan, V, Z, p)
        beta, s6 = _beta_step(plan, V, p, 2.0 * b_hi, s.bisection_steps, clock,
                              b_lo)
        res.history.append({"iteration": it, "gamma": gamma, "beta": beta})
        if progress:
            print(f"  SOS iteration {it}: gamma {gamma:.4g}, beta {beta:.4g}", flush=True)
        if s6 is None:
            break
        if beta > res.beta * (1 + s.stop_tol):
            res.V, res.beta = V, beta
        elif res.V is not None:
            break
        if it == s.iterations:
            break
        v_beta, Vn = _v_step(plan, s6, s8, p, s.eps, clock)
        res.history[-1]["v_step_beta"] = v_beta
        if Vn is None:
            break
        V, g_lo, b_lo = Vn, 1.0, v_beta
    if res.V is None:
        res.status = "failed"
    return res
