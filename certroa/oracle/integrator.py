"""Batched Dormand-Prince 5(4) with one step size per trajectory and per-trajectory stopping.

All active trajectories attempt one step per iteration, each with its own `h`; each accepts or rejects on
its own error norm, so a trajectory's step sequence (and so its label) depends on its own state only, never on
its batch-mates, the chunking or the worker count.  Finished trajectories leave the batch at once.

Why a hand-written integrator: `scipy.integrate.solve_ivp` integrates one system (a batch stacked into one
vector shares one step size, so the stiffest member sets everybody's step and no member can stop early);
`torchdiffeq` shares the step across the batch as well; `diffrax` (JAX, vmap gives per-trajectory steps) and
`torchode` (per-sample steps) would fit but add JAX or another dependency, and neither stops members
individually on the exits below without running the whole batch to the last one.  The method is the classic
pair of Dormand & Prince (1980) (`certroa.oracle.dopri`) with the step control of Hairer, Norsett &
Wanner, I.4 (as in scipy's RK45).

Exit tests after every accepted step (the label is paper eq. oracle):
    f(x) NaN or inf                 -> 0, `undefined` (the field is not defined at a state the trajectory reached,
                                       the initial state included: no solution continues from it);
    ||x|| >= rho_max                -> 0, `diverged`  (checked at step ends);
    x in safe_region (verified)     -> 1, `entered_certified`;
    t = T_max                       -> 1 `converged` if ||x|| < eps_s, else 0 `horizon`.
No exit ever looks at the velocity, so a pole slip that settles at a 2*pi-shifted SEP copy ends as `horizon`.
A step whose stages are not finite is rejected and shrunk; a trajectory whose step shrinks to nothing on such
steps is `undefined` too (f is NaN/inf arbitrarily close to it: an overflow ahead of a blow-up), while one whose
step shrinks to nothing on finite steps (stiff), or that exceeds `max_steps`, raises OracleError.
"""

from __future__ import annotations

import numpy as np

from certroa.errors import OracleError
from certroa.oracle.result import OracleResult

_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_INHERIT_SLOTS = 64  # recording slots per trajectory (at least 4 per inherited point)


def _rms(v: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(v * v, axis=0))


def _initial_step(field, x, f0, rtol, atol, t_max):
    """Per-trajectory first step (Hairer I.4 / scipy `select_initial_step`); `x`, `f0` are `(n, a)`."""
    scale = atol + np.abs(x) * rtol
    d0, d1 = _rms(x / scale), _rms(f0 / scale)
    h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / np.maximum(d1, 1e-300))
    f1 = field(x + h0 * f0)
    d2 = _rms((f1 - f0) / scale) / h0
    big = np.maximum(d1, d2)
    h1 = np.where(big <= 1e-15, np.maximum(1e-6, h0 * 1e-3), (0.01 / np.maximum(big, 1e-300)) ** 0.2)
    return np.minimum(np.minimum(100 * h0, h1), t_max)


def integrate(field, X0: np.ndarray, s, safe_region=None, n_traj: int = 0) -> OracleResult:
    """Label the `(m, n)` initial states `X0` by simulation; `s` is a resolved `OracleSettings`."""
    m, n = X0.shape
    T, rho, eps = float(s.t_max), float(s.rho_max), float(s.eps_s)
    labels, t_dec = np.zeros(m, np.int8), np.zeros(m)
    reasons = np.full(m, "", dtype="<U17")
    stats = {"steps": 0, "rejected": 0, "f_evals": 0}

    ids = np.arange(m)
    x = np.ascontiguousarray(X0.T, dtype=np.float64)
    t = np.zeros(m)
    # Starting states already decided (outside the ball, or inside the safe region).
    done0 = np.linalg.norm(x, axis=0) >= rho
    reasons[done0] = "diverged"
    if safe_region is not None:
        inside = ~done0 & safe_region.contains(X0)
        labels[inside], reasons[inside] = 1, "entered_certified"
        done0 |= inside
    keep = ~done0
    ids, x, t = ids[keep], np.ascontiguousarray(x[:, keep]), t[keep]

    record = n_traj > 0
    slots = max(_INHERIT_SLOTS, 4 * n_traj)
    if record:
        rec = np.full((m, slots, n), np.nan)
    k1 = field(x) if ids.size else x
    undefined = ~np.all(np.isfinite(k1), axis=0)  # f(x0) NaN/inf: no trajectory starts there
    if np.any(undefined):
        reasons[ids[undefined]] = "undefined"
        keep = ~undefined
        ids, x, t, k1 = ids[keep], np.ascontiguousarray(x[:, keep]), t[keep], np.ascontiguousarray(k1[:, keep])
    with np.errstate(all="ignore"):
        h = _initial_step(field, x, k1, s.rtol, s.atol, T) if ids.size else t
    # a NaN trial state in the first-step heuristic leaves h undefined: start small, the control grows it
    h = np.where(np.isfinite(h) & (h > 0), h, 1e-6 * min(T, 1.0))
    stats["f_evals"] += 2 * ids.size
    steps = np.zeros(ids.size, np.int64)

    while ids.size:
        last = t + h >= T * (1 - 1e-14)
        h = np.where(last, T - t, h)
        y, k7, en = field.step(x, k1, h, s.rtol, s.atol)
        finite = np.isfinite(en)  # a NaN/inf step (overflow inside a too-long step) is rejected and shrunk
        acc = finite & (en <= 1.0)
        stats["f_evals"] += 6 * ids.size
        stats["steps"] += int(acc.sum())
        stats["rejected"] += int((~acc).sum())
        with np.errstate(divide="ignore"):
            fac = np.where(finite, _SAFETY * np.where(en > 0, en, 1e-300) ** -0.2, _MIN_FACTOR)
        h_next = h * np.where(acc, np.clip(fac, _MIN_FACTOR, _MAX_FACTOR), np.clip(fac, _MIN_FACTOR, 1.0))

        t = np.where(acc, np.where(last, T, t + h), t)
        x = np.where(acc, y, x)
        k1 = np.where(acc, k7, k1)
        h, steps = h_next, steps + 1

        nrm = np.linalg.norm(x, axis=0)
        und = acc & ~np.all(np.isfinite(k1), axis=0)  # f at the accepted state is NaN/inf (FSAL: k1 = f(x))
        div = acc & ~und & (nrm >= rho)
        fin = acc & ~und & ~div & (t >= T)
        ent = np.zeros_like(acc)
        if safe_region is not None:
            cand = np.flatnonzero(acc & ~und & ~div & ~fin)
            if cand.size:
                ent[cand] = safe_region.contains(x[:, cand].T)
        if record:
            live = acc & ~div & ~und
            slot = np.minimum((t[live] / T * slots).astype(np.int64), slots - 1)
            rid = ids[live]
            empty = np.isnan(rec[rid, slot, 0])
            rec[rid[empty], slot[empty]] = x[:, live][:, empty].T
        conv = fin & (nrm < eps)
        for mask, lab, why in ((und, 0, "undefined"), (div, 0, "diverged"), (ent, 1, "entered_certified"),
                               (conv, 1, "converged"), (fin & ~conv, 0, "horizon")):
            labels[ids[mask]], reasons[ids[mask]], t_dec[ids[mask]] = lab, why, t[mask]
        stuck = ~(und | div | ent | fin) & ((steps >= s.max_steps) | ~(h > 1e-13 * np.maximum(t, 1.0)))
        # stuck on stages that are not finite: f is undefined (NaN/inf) arbitrarily close to the trajectory
        lost = stuck & ~finite
        labels[ids[lost]], reasons[ids[lost]], t_dec[ids[lost]] = 0, "undefined", t[lost]
        und, stuck = und | lost, stuck & finite
        ended = und | div | ent | fin
        if np.any(stuck):
            k = np.flatnonzero(stuck)[0]
            raise OracleError(f"integration from x0 = {X0[ids[k]].tolist()} failed at t = {t[k]:.6g} s of T_max = "
                              f"{T:.6g} s after {int(steps[k])} steps (step size {h[k]:.3g}); the system may be stiff "
                              "or blow up: raise max_steps, loosen rtol/atol, or lower rho_max")
        keep = ~ended
        if not keep.all():
            ids, t, h, steps = ids[keep], t[keep], h[keep], steps[keep]
            x, k1 = np.ascontiguousarray(x[:, keep]), np.ascontiguousarray(k1[:, keep])

    inh, frm = (_subsample(rec, labels, n_traj) if record else (np.zeros((0, n)), np.zeros(0, np.int64)))
    return OracleResult(labels, reasons, t_dec, inh, frm, m, s.to_dict(), stats)


def _subsample(rec: np.ndarray, labels: np.ndarray, n_traj: int):
    """`n_traj` recorded states per stable trajectory, evenly spread over its recorded slots (eq. inherit)."""
    pts, frm = [], []
    for r in np.flatnonzero(labels == 1):
        filled = np.flatnonzero(~np.isnan(rec[r, :, 0]))
        if filled.size == 0:
            continue
        pick = np.unique(np.round(np.linspace(0, filled.size - 1, min(n_traj, filled.size))).astype(int))
        pts.append(rec[r, filled[pick]])
        frm.append(np.full(pick.size, r, np.int64))
    if not pts:
        return np.zeros((0, rec.shape[2])), np.zeros(0, np.int64)
    return np.concatenate(pts), np.concatenate(frm)
