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
    `|g(x) - g(z)| <= L_g ||x - z||_2 <= L_g r` (these steps are the strategy `SoundCellTest`, `cell_test.py`,
    which the verdict records; only for cells where the candidate reports finite sups of `||grad V||` and
    `||Hess V||`: neural candidates with "affine" / "crown" bounds report inf, where that bound would be inf or
    NaN, so the field's norms are not computed for them); or when the candidate's direct bound `lie_upper` is `< 0`
    (given `c` and E, it may bound g on `cell ∩ S \\ E` only - e.g. `g + l (c - V) + m (q_E - c_E)`, `l, m >= 0`,
    which is `>= g` there - the only part of the cell the claim needs).  The value bound `v_lo` comes first
    (`Candidate.value_bounds`, cheap); derivative bounds are computed for the remaining cells only.
    `g_hi(z)` encloses f(z) by interval evaluation and covers round-off of grad V(z) by `roundoff` (computed only
    for the cells the direct bound left unproven);
  * a counterexample when its centre is in `S`, outside `E` and `g(z) >= 0` (rigorous lower bound);
  * otherwise split, up to `max_depth` bisections; cells still failing then leave the verdict inconclusive.
Cells are made and split by `certroa.certificates.cells`.  Before the test each cell is contracted to the
candidate's rigorous box around `cell ∩ {V <= c}` (`Candidate.contract`, setting `contract`): only that part has
to be proven, so cells straddling the boundary are tested on what lies inside; a candidate without `contract`
has its straddling cells tested whole.
A system built by a linear change of coordinates (`systems.transform`) carries `meta["field_rel_error"]`
delta (its exact field is `(I + G) f`, `||G|| <= delta`); every cell bound then adds
`delta sup||grad V|| sup||f||`.  All arithmetic is float64.

What was proven is recorded in the verdict (issue #14): the system's fingerprint, the candidate's identity
(`Candidate.identity()`: P, the network weights' or the expression's digest), the box D verified on and whether
it contains all of `{V <= c}` (the candidate's proven `sublevel_box`) or only `{x in D : V <= c}` was proven
(`domain`), the exclusion set (its subject digest, its state and its proof record: E must pass
`certroa.regions.trust.require_verified` for this system) and the cell-test strategy.  A region made from a
verdict (`certificates.records.verifier_record`) must be the set the verdict proved.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from certroa.certificates.candidate import Candidate
from certroa.certificates.cell_pool import PIECE_CELLS, cell_job, classify_on
from certroa.certificates.cell_test import PRODUCTION, SoundCellTest, strategy_name
from certroa.certificates.cells import domain_box, faces, grid, split
from certroa.errors import ConfigError
from certroa.regions import Ball, QuadraticSublevel, Region
from certroa.regions.proof import subject_digest
from certroa.regions.proof_kinds import region_state
from certroa.regions.trust import require_verified
from certroa.settings import VerifierSettings
from certroa.systems.bounds import f_norm, jac_norm


@dataclass
class Verdict:
    """Result of `verify_level`.

    `status` is `verified` (claim proven), `refuted` (a state in `{V <= c} \\ E` with `Vdot >= 0`), or
    `inconclusive` (budget exhausted, or `{V <= c}` reaches the domain boundary); `reason` says which.
    `counterexamples` `(k, n)` are such states; `counterexample_lo/hi` `(k, n)` their cells.  `strategy` names
    the cell test (`SoundCellTest.name`); only a `"production"` verdict proves anything (`proven`).

    What was proven (module docstring): `system` (fingerprint), `candidate` (`Candidate.identity()`, None for a
    candidate without one), `domain` `{"lo", "hi", "contains_sublevel"}` (the box verified on; `contains_sublevel`
    when it is the candidate's proven box around all of `{V <= c}`), `exclusion` `{"type", "subject", "state"}` or
    None, `exclusion_record` (E's ProofRecord), `coordinates` (the system's `meta["linear_change"]` with its
    `field_rel_error`, or None).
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
    strategy: str = PRODUCTION
    system: str | None = None
    candidate: dict | None = None
    domain: dict | None = None
    exclusion: dict | None = None
    exclusion_record: Any = None
    coordinates: dict | None = None

    @property
    def verified(self) -> bool:
        """The claim holds under the verdict's cell test (see `proven` for the production one)."""
        return self.status == "verified"

    @property
    def proven(self) -> bool:
        """Verified by the sound production cell test: the only verdict a region of kind verified may rest on."""
        return self.verified and self.strategy == PRODUCTION

    def evidence(self) -> dict:
        """JSON-able summary (no arrays except the first counterexamples; the exclusion's record is in the
        region's proof record, not here)."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "exclusion_record"}
        for k in ("counterexamples", "counterexample_lo", "counterexample_hi"):
            d[k] = np.asarray(d[k])[:8].tolist()
        return d


# -- exclusion --------------------------------------------------------------------------------------
def _check_exclusion(exclude: Region | None, system) -> dict | None:
    """The exclusion's description for the verdict; it must be a proven set of this system (`require_verified`)."""
    if exclude is None:
        return None
    if not isinstance(exclude, (QuadraticSublevel, Ball)) or exclude.n != system.n:
        raise ConfigError("exclude must be a verified QuadraticSublevel or Ball in R^n lying in the ROA "
                          "(e.g. certroa.certificates.sep_neighbourhood(system))")
    require_verified(exclude, system, role="exclude")
    return {"type": exclude.type_name, "subject": subject_digest(exclude), "state": region_state(exclude)}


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


def classify_cells(system, candidate, c, exclude, lo, hi, s: VerifierSettings,
                   cell_test: SoundCellTest | None = None):
    """Classify cells: returns codes `(m,)` int8 (0 fail, 1 outside, 2 excluded, 3 proven, 4 proven
    directly, 5 counterexample) and the centres.  `cell_test`: the strategy (default `SoundCellTest()`)."""
    cell_test = SoundCellTest() if cell_test is None else cell_test
    m = lo.shape[0]
    code = np.zeros(m, np.int8)
    v_lo, _ = candidate.value_bounds(lo, hi)  # cheap first: cells outside {V <= c} need nothing more
    code[v_lo > c] = 1
    live = code == 0
    code[live & cell_test.accepted_unproven(lo, hi)] = 3
    live = code == 0
    ex = np.zeros(m, bool)
    ex[live] = _inside_exclusion(exclude, lo[live], hi[live])
    code[ex] = 2
    idx = np.flatnonzero(code == 0)
    z = 0.5 * (lo + hi)
    if idx.size == 0:
        return code, z
    L, H, Z = lo[idx], hi[idx], z[idx]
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
    if rest.size:  # g at the centre: for the Lipschitz bound and the counterexample test of these cells only
        g_lo, g_hi = _centre_lie(system, candidate, Z[rest], s.roundoff)
        # the Lipschitz bound needs finite sups of ||grad V|| and ||Hess V||; a candidate without them (neural
        # "affine" / "crown" bounds report inf) has no Lipschitz fallback: its bound would be inf or NaN (never
        # < 0), so the field's norms (two interval tapes per cell) are not computed for those cells
        lipable = np.isfinite(cb.grad_sup[rest]) & np.isfinite(cb.hess_sup[rest])
        ok = np.zeros(rest.size, bool)
        if np.any(lipable):
            sel = rest[lipable]
            Lr, Hr = L[sel], H[sel]
            fs, dfs = f_norm(system, Lr, Hr), jac_norm(system, Lr, Hr)
            lip = cell_test.lipschitz(cb.hess_sup[sel], cb.grad_sup[sel], fs, dfs)
            r = cell_test.covering_radius(Lr, Hr)
            bound = g_hi[lipable] + lip * r * (1 + 1e-12)
            if delta > 0:
                bound = bound + delta * cb.grad_sup[sel] * fs * (1 + 1e-12)
            ok[lipable] = bound < 0
        code[idx[rest[ok]]] = 3
        failing = ~ok
        if np.any(failing):
            zf = Z[rest[failing]]
            bad = g_lo[failing] >= 0
            bad &= candidate.value(zf) <= c
            if exclude is not None:
                bad &= ~exclude.contains(zf)
            code[idx[rest[failing][bad]]] = 5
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


def verify_level(system, candidate: Candidate, c: float, *, exclude: Region | None = None, domain=None,
                 settings: VerifierSettings | None = None, cell_test: SoundCellTest | None = None,
                 executor=None, piece_cells: int = PIECE_CELLS) -> Verdict:
    """Prove `grad V . f < 0` on `{V <= c} \\ exclude` (module docstring), or find a counterexample.

    Args:
        system: the `System` (f and its rigorous bounds).
        candidate: the Lyapunov candidate.
        c: the level.
        exclude: verified closed set around the SEP in the ROA (QuadraticSublevel or Ball, a proven set of this
            system: `certroa.regions.trust.require_verified`), or None.
        domain: optional box (`Box` or `(lo, hi)`); needed when the candidate has no `sublevel_box`.
        settings: budget and tolerances (default `VerifierSettings()`).
        cell_test: the cell test's strategy (default `SoundCellTest()`, the production one; tests pass mutants).
        executor: a `concurrent.futures.Executor` (e.g. Dask, `certroa.executors.open_executor`) that classifies
            each batch in pieces of `piece_cells` cells (`cell_pool.py`); the verdict is the serial one.  None:
            this process.
    """
    t0 = time.perf_counter()
    cell_test = SoundCellTest() if cell_test is None else cell_test
    strategy = strategy_name(cell_test)
    if candidate.n != system.n:
        raise ConfigError(f"candidate lives in R^{candidate.n}, system in R^{system.n}")
    ex_info = _check_exclusion(exclude, system)
    c = float(c)
    s = VerifierSettings() if settings is None else settings
    lo0, hi0, face_check = domain_box(candidate, c, domain)
    n_grid = float(s.initial_split) ** system.n
    lin = system.meta.get("linear_change")
    claim = dict(system=system.fingerprint, candidate=candidate.identity(),
                  domain={"lo": lo0.tolist(), "hi": hi0.tolist(), "contains_sublevel": not face_check},
                  exclusion=ex_info, exclusion_record=None if exclude is None else exclude.proof,
                  coordinates=None if lin is None else {**lin, "field_rel_error": system.meta["field_rel_error"]})
    stats = dict(n_cells=0, n_proven=0, n_proven_direct=0, n_outside=0, n_excluded=0, n_unresolved=0,
                 depth_reached=0)
    empty = np.zeros((0, system.n))
    cex, cex_lo, cex_hi = empty, empty, empty

    def done(status, reason, boundary=False):
        return Verdict(status, c, reason, cex, cex_lo, cex_hi, time_s=time.perf_counter() - t0,
                       settings=asdict(s), domain_boundary=boundary, strategy=strategy, **stats, **claim)

    # the first grid (or the faces' grids) alone is over budget, and would not fit in memory at large n
    if n_grid > s.max_cells:
        stats["n_unresolved"] = int(min(n_grid, 2**62))
        return done("inconclusive", f"the initial grid has initial_split^n = {s.initial_split}^{system.n} = "
                    f"{n_grid:.3g} cells, more than max_cells={s.max_cells}")
    if face_check:  # V > c on the domain boundary, proven on face cells (same budget rules)
        flo, fhi = faces(lo0, hi0, s.initial_split)
        depth = np.zeros(flo.shape[0], int)
        while flo.shape[0]:
            fail = ~(candidate.value_bounds(flo, fhi)[0] > c)
            stats["n_cells"] += flo.shape[0]
            if np.any(fail & (candidate.value(0.5 * (flo + fhi)) <= c)):
                return done("inconclusive", "the sublevel set {V <= c} reaches the boundary of the domain", True)
            if np.any(fail & (depth >= s.max_depth)) or stats["n_cells"] > s.max_cells:
                return done("inconclusive", "could not prove V > c on the domain boundary within the budget", True)
            flo, fhi = split(flo[fail], fhi[fail])
            depth = np.concatenate([depth[fail], depth[fail]]) + 1

    job = None if executor is None else cell_job(system, candidate, exclude, s, cell_test)
    qlo, qhi = grid(lo0, hi0, s.initial_split)
    qdepth = np.zeros(qlo.shape[0], int)
    while qlo.shape[0]:
        if stats["n_cells"] + min(s.batch, qlo.shape[0]) > s.max_cells:
            stats["n_unresolved"] += qlo.shape[0]
            return done("inconclusive", f"cell budget max_cells={s.max_cells} exhausted")
        blo, bhi, bd = qlo[:s.batch], qhi[:s.batch], qdepth[:s.batch]
        qlo, qhi, qdepth = qlo[s.batch:], qhi[s.batch:], qdepth[s.batch:]
        blo, bhi, empty = _contract(candidate, c, blo, bhi, s)
        if executor is None:
            code, z = classify_cells(system, candidate, c, exclude, blo, bhi, s, cell_test)
        else:
            code, z = classify_on(executor, job, c, blo, bhi, piece_cells)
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
            clo, chi = split(blo[fail], bhi[fail])
            cd = np.concatenate([bd[fail], bd[fail]]) + 1
            qlo, qhi, qdepth = np.concatenate([qlo, clo]), np.concatenate([qhi, chi]), np.concatenate([qdepth, cd])
    return done("verified", "Vdot < 0 proven on every cell of {V <= c} outside the exclusion")
