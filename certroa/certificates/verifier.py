"""Sound adaptive-cell verifier of the decrease condition `Vdot < 0` on `{V <= c}` minus a verified SEP set.

Claim proven by a `verified` verdict.  Let `S = {x in D : V(x) <= c}` with `D` a box that either contains
all of `{V <= c}` (the candidate's `sublevel_box`) or on whose boundary `V > c` is proven, and let `E` be
the excluded set: a closed region of kind `verified` inside the region of attraction of the equilibrium x*,
with x* in its interior (e.g. `sep_neighbourhood`, built around the proven `System.equilibrium_box`; f(0) = 0
is not assumed anywhere, and E need not be positively invariant).  If `Vdot(x) < 0` for every `x in S \\ E`,
then `S` is in the ROA of x*:

* a trajectory from `x0 in S` that never enters `E` stays in `S` (V is strictly decreasing while it is in
  `S \\ E`, so it cannot reach `V > c`, nor the boundary of `D` where `V > c`);
* its omega-limit set `W` is non-empty, compact, invariant, in `cl(S \\ E)`, and V is constant on `W`
  (V decreases and is bounded below on the compact `S`), so `Vdot = 0` on `W`, hence `W` lies in `E`;
  a point of `W` in `E` has its trajectory (inside the invariant `W`) converging to x*, so x* is
  in `W`, an interior point of `E` - and then the trajectory does enter `E`.  Contradiction.  Trajectories
  that enter `E` converge because `E` is in the ROA.

Cell test.  `D` is covered by axis boxes (cells), refined by bisection of the longest edge.  A cell is
  * dropped as outside when `v_lo > c` (no point of `S`);
  * dropped as excluded when it lies inside `E` (rigorous box-inside-ellipsoid/ball test);
  * proven when `g_hi(z) + L_g r < 0`, `g = grad V . f`, z the centre, `r = ||hi - lo||_2 / 2` the l2
    covering radius, `L_g = sup||Hess V|| sup||f|| + sup||grad V|| sup||Df||` over the cell (all l2
    norms, rigorous: candidate `cell_bounds`, `systems.bounds.f_norm` / `jac_norm`), since
    `|g(x) - g(z)| <= L_g ||x - z||_2 <= L_g r`; or when the candidate's direct bound `lie_upper` is `< 0`
    (given `c` and E, it may bound g on `cell ∩ S \\ E` only - e.g. `g + l (c - V) + m (q_E - c_E)`, `l, m >= 0`,
    which is `>= g` there - the only part of the cell the claim needs).  The value bound `v_lo` comes first
    (`Candidate.value_bounds`, cheap); derivative bounds are computed for the remaining cells only.
    `g_hi(z)` encloses f(z) by interval evaluation and covers round-off of grad V(z) by `roundoff`;
  * a counterexample when its centre is in `S`, outside `E` and `g(z) >= 0` (rigorous lower bound);
  * otherwise split, up to `max_depth` bisections; cells still failing then leave the verdict inconclusive.
Before the test each cell is contracted to the candidate's rigorous box around `cell ∩ {V <= c}`
(`Candidate.contract`, setting `contract`): only that part has to be proven, so cells straddling the boundary
are tested on what lies inside; a candidate without `contract` has its straddling cells tested whole.
A system built by a linear change of coordinates (`systems.transform`) carries `meta["field_rel_error"]`
delta (its exact field is `(I + G) f`, `||G|| <= delta`); every cell bound then adds
`delta sup||grad V|| sup||f||`.  All arithmetic is float64.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from certroa.certificates.candidate import Candidate
from certroa.errors import ConfigError
from certroa.regions import Ball, QuadraticSublevel, Region
from certroa.systems.bounds import f_norm, jac_norm

_MUTATIONS = (None, "drop_hessian", "linf_radius", "skip_sep_cells")


@dataclass(frozen=True)
class VerifierSettings:
    """Budget and tolerances of `verify_level`.

    Attributes:
        initial_split: cells per axis of the initial grid on the domain (`initial_split^n` cells).
        max_depth: bisections allowed below an initial cell (each halves its longest edge).
        max_cells: total cells examined before giving up (inconclusive).
        batch: cells bounded per vectorised batch.
        use_lie_upper: also use the candidate's direct Lie-derivative bound (min-combined).
        roundoff: relative slack on `|grad V(z)| . |f(z)|` covering float64 round-off of grad V at centres.
        time_limit: seconds before giving up (inconclusive); None for no limit.
        max_counterexamples: counterexample states kept in the verdict.
        contract: shrink each cell to the candidate's box around `cell ∩ {V <= c}` first (`Candidate.contract`).
        multipliers: pass the level and the exclusion to the candidate's `lie_upper`, which may then bound Vdot
            on `cell ∩ {V <= c} \\ E` only (per-cell S-procedure multipliers, e.g. the neural candidate's).
        _mutation: TEST ONLY - deliberately unsound variants used by the mutation tests:
            "drop_hessian" (L_g without the Hessian term), "linf_radius" (l2 L_g with the l-inf half-width),
            "skip_sep_cells" (cells containing the SEP accepted with zero margin, no exclusion needed).
    """

    initial_split: int = 4
    max_depth: int = 60
    max_cells: int = 3_000_000
    batch: int = 100_000
    use_lie_upper: bool = True
    roundoff: float = 1e-12
    time_limit: float | None = None
    max_counterexamples: int = 64
    contract: bool = True
    multipliers: bool = True
    _mutation: str | None = None

    def __post_init__(self):
        if self.initial_split < 1 or self.max_depth < 0 or self.max_cells < 1 or self.batch < 1:
            raise ConfigError("VerifierSettings: initial_split >= 1, max_depth >= 0, max_cells >= 1, batch >= 1")
        if self._mutation not in _MUTATIONS:
            raise ConfigError(f"VerifierSettings._mutation must be one of {_MUTATIONS} (test-only)")


@dataclass
class Verdict:
    """Result of `verify_level`.

    `status` is `verified` (claim proven), `refuted` (a state in `{V <= c} \\ E` with `Vdot >= 0`), or
    `inconclusive` (budget exhausted, or `{V <= c}` reaches the domain boundary); `reason` says which.
    `counterexamples` `(k, n)` are such states; `counterexample_lo/hi` `(k, n)` their cells.
    """

    status: str
    c: float
    reason: str
    counterexamples: np.ndarray
    counterexample_lo: np.ndarray
    counterexample_hi: np.ndarray
    n_cells: int = 0
    n_proven: int = 0
    n_proven_direct: int = 0
    n_outside: int = 0
    n_excluded: int = 0
    n_unresolved: int = 0
    depth_reached: int = 0
    time_s: float = 0.0
    settings: dict = field(default_factory=dict)
    domain_boundary: bool = False  # inconclusive because V > c could not be proven on the domain's faces

    @property
    def verified(self) -> bool:
        return self.status == "verified"

    def evidence(self) -> dict:
        """JSON-able summary (no arrays except the first counterexamples)."""
        d = asdict(self)
        for k in ("counterexamples", "counterexample_lo", "counterexample_hi"):
            d[k] = np.asarray(d[k])[:8].tolist()
        return d


# -- exclusion --------------------------------------------------------------------------------------
def _check_exclusion(exclude: Region | None, n: int) -> None:
    if exclude is None:
        return
    if not isinstance(exclude, (QuadraticSublevel, Ball)) or exclude.kind != "verified" or exclude.n != n:
        raise ConfigError("exclude must be a verified QuadraticSublevel or Ball in R^n lying in the ROA "
                          "(e.g. certroa.certificates.sep_neighbourhood(system))")


def _inside_exclusion(exclude: Region | None, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """`(m,)` True where the whole box is proven inside the (closed) exclusion set."""
    if exclude is None:
        return np.zeros(lo.shape[0], bool)
    z, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    if isinstance(exclude, Ball):
        far = np.linalg.norm(z - exclude.center, axis=1) + np.linalg.norm(h, axis=1)
        return far * (1 + 1e-12) <= exclude.radius
    P = exclude.P
    # x = z + d, |d| <= h:  x^T P x <= z^T P z + 2 |P z| . h + h^T |P| h
    vmax = (np.einsum("mi,ij,mj->m", z, P, z) + 2 * np.sum(np.abs(z @ P) * h, 1)
            + np.einsum("mi,ij,mj->m", h, np.abs(P), h))
    vabs = np.einsum("mi,ij,mj->m", np.abs(z), np.abs(P), np.abs(z))  # round-off scale, with cancellation in z^T P z
    return vmax * (1 + 1e-12) + 1e-12 * vabs + 1e-300 <= exclude.c


# -- the cell test ----------------------------------------------------------------------------------
def _centre_lie(system, candidate: Candidate, z: np.ndarray, roundoff: float):
    """Rigorous `(g_lo, g_hi)` of `g(z) = grad V(z) . f(z)`: f(z) by intervals, grad V(z) with relative slack."""
    gz = candidate.grad(z)
    flo, fhi = system.f_interval(z, z)
    a, b = gz * flo, gz * fhi
    slack = roundoff * np.sum(np.abs(gz) * np.maximum(np.abs(flo), np.abs(fhi)), 1) + 1e-300
    return np.sum(np.minimum(a, b), 1) - slack, np.sum(np.maximum(a, b), 1) + slack


def _test_cells(system, candidate, c, exclude, lo, hi, s: VerifierSettings):
    """Classify cells: returns codes `(m,)` int8 (0 fail, 1 outside, 2 excluded, 3 proven, 4 proven
    directly, 5 counterexample) and the centres."""
    m = lo.shape[0]
    code = np.zeros(m, np.int8)
    v_lo, _ = candidate.value_bounds(lo, hi)  # cheap first: cells outside {V <= c} need nothing more
    code[v_lo > c] = 1
    live = code == 0
    if s._mutation == "skip_sep_cells":  # TEST ONLY: zero margin at the SEP, cells around it accepted unproven
        code[live & np.all((lo <= 0) & (hi >= 0), axis=1)] = 3
        live = code == 0
    ex = np.zeros(m, bool)
    ex[live] = _inside_exclusion(exclude, lo[live], hi[live])
    code[ex] = 2
    idx = np.flatnonzero(code == 0)
    z = 0.5 * (lo + hi)
    if idx.size == 0:
        return code, z
    L, H, Z = lo[idx], hi[idx], z[idx]
    g_lo, g_hi = _centre_lie(system, candidate, Z, s.roundoff)
    proven = np.zeros(idx.size, bool)
    delta = float(system.meta.get("field_rel_error", 0.0))
    # multipliers: the candidate may bound Vdot on cell ∩ {V <= c} \ E only (module docstring)
    level, ex_set = (c, exclude) if s.multipliers else (None, None)
    cb, direct = candidate.bounds_and_lie(system, L, H, level, ex_set, lie=s.use_lie_upper)
    if direct is not None:  # cheap direct bound first; the Lipschitz bound only where it did not prove
        direct = np.asarray(direct, dtype=np.float64)
        if delta > 0:  # exact field = (I + G) f, ||G|| <= delta (systems.transform)
            direct = direct + delta * cb.grad_sup * f_norm(system, L, H) * (1 + 1e-12)
        proven = direct < 0
        code[idx[proven]] = 4
    rest = np.flatnonzero(~proven)
    if rest.size:
        Lr, Hr = L[rest], H[rest]
        fs, dfs = f_norm(system, Lr, Hr), jac_norm(system, Lr, Hr)
        lip = cb.hess_sup[rest] * fs + cb.grad_sup[rest] * dfs
        if s._mutation == "drop_hessian":  # TEST ONLY: unsound, misses the change of grad V along the cell
            lip = cb.grad_sup[rest] * dfs
        r = 0.5 * np.linalg.norm(Hr - Lr, axis=1)
        if s._mutation == "linf_radius":  # TEST ONLY: unsound pairing of the l2 constant with the l-inf radius
            r = 0.5 * np.max(Hr - Lr, axis=1)
        bound = g_hi[rest] + lip * r * (1 + 1e-12)
        if delta > 0:
            bound = bound + delta * cb.grad_sup[rest] * fs * (1 + 1e-12)
        ok = bound < 0
        code[idx[rest[ok]]] = 3
        proven[rest[ok]] = True
    failing = np.flatnonzero(~proven)
    if failing.size:
        zf = Z[failing]
        bad = g_lo[failing] >= 0
        bad &= candidate.value(zf) <= c
        if exclude is not None:
            bad &= ~exclude.contains(zf)
        code[idx[failing[bad]]] = 5
    return code, z


def _contract(candidate: Candidate, c: float, lo: np.ndarray, hi: np.ndarray, s: VerifierSettings):
    """Shrink each cell to a box containing `cell ∩ {V <= c}` (candidate's `contract`); `(lo, hi, empty)`.

    Only `cell ∩ S` has to be proven, so testing and splitting the contracted box keeps the cover of S.
    Empty intersections come back as degenerate boxes (flagged `empty`, counted as outside)."""
    empty = np.zeros(lo.shape[0], bool)
    if not s.contract:
        return lo, hi, empty
    out = candidate.contract(lo, hi, c)
    if out is None:
        return lo, hi, empty
    clo, chi = np.maximum(np.asarray(out[0], np.float64), lo), np.minimum(np.asarray(out[1], np.float64), hi)
    empty = np.any(clo > chi, axis=1)
    chi[empty] = clo[empty] = np.clip(clo[empty], lo[empty], hi[empty])
    return clo, chi, empty


def _split(lo: np.ndarray, hi: np.ndarray):
    """Bisect every box along its longest edge; returns `(2m, n)` children."""
    m = lo.shape[0]
    ax = np.argmax(hi - lo, axis=1)
    mid = 0.5 * (lo[np.arange(m), ax] + hi[np.arange(m), ax])
    lo2, hi1 = lo.copy(), hi.copy()
    hi1[np.arange(m), ax] = mid
    lo2[np.arange(m), ax] = mid
    return np.concatenate([lo, lo2]), np.concatenate([hi1, hi])


def _grid(lo: np.ndarray, hi: np.ndarray, k: int):
    n = lo.size
    edges = [np.linspace(lo[i], hi[i], k + 1) for i in range(n)]
    idx = np.stack(np.meshgrid(*[np.arange(k)] * n, indexing="ij"), -1).reshape(-1, n)
    glo = np.stack([edges[i][idx[:, i]] for i in range(n)], 1)
    ghi = np.stack([edges[i][idx[:, i] + 1] for i in range(n)], 1)
    return glo, ghi


def _domain(candidate: Candidate, c: float, domain):
    """Box `(lo, hi, needs_face_check)`: the candidate's proven sublevel box when it fits the domain."""
    box = candidate.sublevel_box(c)
    if domain is not None:
        dlo, dhi = (np.asarray(domain.lo, float), np.asarray(domain.hi, float)) if hasattr(domain, "lo") \
            else (np.asarray(domain[0], float), np.asarray(domain[1], float))
        if dlo.shape != (candidate.n,) or dhi.shape != (candidate.n,) or np.any(dlo >= dhi):
            raise ConfigError(f"domain must be a Box or (lo, hi) of shape ({candidate.n},) with lo < hi")
        if box is not None and np.all(box[0] >= dlo) and np.all(box[1] <= dhi):
            return box[0], box[1], False
        return dlo, dhi, True
    if box is None:
        raise ConfigError("this candidate cannot bound {V <= c}; pass domain=(lo, hi), a box whose boundary "
                          "lies outside the sublevel set")
    return box[0], box[1], False


def _faces(lo: np.ndarray, hi: np.ndarray, k: int):
    """Initial cells on the 2n faces of the box (each a degenerate box, zero width on one axis)."""
    n = lo.size
    out_lo, out_hi = [], []
    for i in range(n):
        for side in (lo[i], hi[i]):
            a, b = lo.copy(), hi.copy()
            a[i] = b[i] = side
            glo, ghi = _grid(a, b, k)
            out_lo.append(glo)
            out_hi.append(ghi)
    return np.concatenate(out_lo), np.concatenate(out_hi)


def verify_level(system, candidate: Candidate, c: float, *, exclude: Region | None = None, domain=None,
                 settings: VerifierSettings = VerifierSettings()) -> Verdict:
    """Prove `grad V . f < 0` on `{V <= c} \\ exclude` (module docstring), or find a counterexample.

    Args:
        system: the `System` (f and its rigorous bounds).
        candidate: the Lyapunov candidate.
        c: the level.
        exclude: verified closed set around the SEP in the ROA (QuadraticSublevel or Ball), or None.
        domain: optional box (`Box` or `(lo, hi)`); needed when the candidate has no `sublevel_box`.
        settings: budget and tolerances.
    """
    t0 = time.perf_counter()
    if candidate.n != system.n:
        raise ConfigError(f"candidate lives in R^{candidate.n}, system in R^{system.n}")
    _check_exclusion(exclude, system.n)
    c = float(c)
    s = settings
    lo0, hi0, faces = _domain(candidate, c, domain)
    stats = dict(n_cells=0, n_proven=0, n_proven_direct=0, n_outside=0, n_excluded=0, n_unresolved=0,
                 depth_reached=0)
    empty = np.zeros((0, system.n))
    cex, cex_lo, cex_hi = empty, empty, empty

    def done(status, reason, boundary=False):
        return Verdict(status, c, reason, cex, cex_lo, cex_hi, time_s=time.perf_counter() - t0,
                       settings=asdict(s), domain_boundary=boundary, **stats)

    if faces:  # V > c on the domain boundary, proven on face cells (same budget rules)
        flo, fhi = _faces(lo0, hi0, s.initial_split)
        depth = np.zeros(flo.shape[0], int)
        while flo.shape[0]:
            if s.time_limit is not None and time.perf_counter() - t0 > s.time_limit:  # the face check counts too
                return done("inconclusive", f"time limit {s.time_limit} s reached (domain boundary check)")
            fail = ~(candidate.value_bounds(flo, fhi)[0] > c)
            stats["n_cells"] += flo.shape[0]
            if np.any(fail & (candidate.value(0.5 * (flo + fhi)) <= c)):
                return done("inconclusive", "the sublevel set {V <= c} reaches the boundary of the domain", True)
            if np.any(fail & (depth >= s.max_depth)) or stats["n_cells"] > s.max_cells:
                return done("inconclusive", "could not prove V > c on the domain boundary within the budget", True)
            flo, fhi = _split(flo[fail], fhi[fail])
            depth = np.concatenate([depth[fail], depth[fail]]) + 1

    qlo, qhi = _grid(lo0, hi0, s.initial_split)
    qdepth = np.zeros(qlo.shape[0], int)
    while qlo.shape[0]:
        if s.time_limit is not None and time.perf_counter() - t0 > s.time_limit:
            stats["n_unresolved"] += qlo.shape[0]
            return done("inconclusive", f"time limit {s.time_limit} s reached")
        if stats["n_cells"] + min(s.batch, qlo.shape[0]) > s.max_cells:
            stats["n_unresolved"] += qlo.shape[0]
            return done("inconclusive", f"cell budget max_cells={s.max_cells} exhausted")
        blo, bhi, bd = qlo[:s.batch], qhi[:s.batch], qdepth[:s.batch]
        qlo, qhi, qdepth = qlo[s.batch:], qhi[s.batch:], qdepth[s.batch:]
        blo, bhi, empty = _contract(candidate, c, blo, bhi, s)
        code, z = _test_cells(system, candidate, c, exclude, blo, bhi, s)
        code[empty] = 1
        stats["n_cells"] += blo.shape[0]
        stats["depth_reached"] = max(stats["depth_reached"], int(bd.max()))
        stats["n_outside"] += int(np.sum(code == 1))
        stats["n_excluded"] += int(np.sum(code == 2))
        stats["n_proven"] += int(np.sum((code == 3) | (code == 4)))
        stats["n_proven_direct"] += int(np.sum(code == 4))
        bad = code == 5
        if np.any(bad):
            k = s.max_counterexamples
            cex, cex_lo, cex_hi = z[bad][:k], blo[bad][:k], bhi[bad][:k]
            return done("refuted",
                        f"Vdot >= 0 at {int(bad.sum())} cell centres inside {{V <= c}} outside the exclusion")
        fail = code == 0
        deep = fail & (bd >= s.max_depth)
        if np.any(deep):
            stats["n_unresolved"] += int(deep.sum()) + qlo.shape[0]
            cex_lo, cex_hi = blo[deep][:s.max_counterexamples], bhi[deep][:s.max_counterexamples]
            return done("inconclusive", f"{int(deep.sum())} cells still undecided at max_depth={s.max_depth}")
        fail &= ~deep
        if np.any(fail):
            clo, chi = _split(blo[fail], bhi[fail])
            cd = np.concatenate([bd[fail], bd[fail]]) + 1
            qlo, qhi, qdepth = np.concatenate([qlo, clo]), np.concatenate([qhi, chi]), np.concatenate([qdepth, cd])
    return done("verified", "Vdot < 0 proven on every cell of {V <= c} outside the exclusion")
