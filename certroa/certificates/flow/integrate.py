"""Batched validated integration of boxes until each enters a target K (or stops), with per-box step control.

**Theorem relied on.** Let K lie in the region of attraction A of the SEP.  If for a box B there is one time
`t >= 0` such that every solution from B exists on `[0, t]` and `phi(t, B)` lies in K, then B lies in A: for
`x0 in B`, `y = phi(t, x0)` is in K, hence `phi(s, y) = phi(s + t, x0)` tends to the SEP as `s -> inf`.  K need
not be forward invariant.  Existence on each step comes from the a-priori enclosure (Picard-Lindelof,
`step.TaylorStep.apriori`), the enclosure of `phi(t_k, B)` from the validated Taylor step (`step.py`, or the
second-order `step2.py`), so a box
is reported `entered` only when the enclosure of the WHOLE box at ONE common time `t_k` passed the entry test.

Step control is per box and deterministic: each box carries its own step h; after an accepted step the next is
`h * clip(0.9 (tol / rho)^(1/p), 0.3, 2)`, `rho` the largest radius of the remainder term and
`tol = rel_tol * width + abs_tol` (order 1 keeps h: its remainder `h f(Y)` is the motion itself); a failed
a-priori enclosure halves h (retried within the same step).  Every
computation is elementwise over the batch, so a box's result does not depend on which other boxes share its
batch (tested bitwise).

Stop reasons (`REASONS`): `entered` (proven), `width` (hull edge above `width_limit`), `domain` (hull outside
`[-domain, domain]^n`), `stalled` (no a-priori enclosure with `h >= h_min`), `steps`, `time` (`t_max`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from certroa.certificates.flow.lohner import LohnerSet
from certroa.certificates.flow.step import TaylorStep
from certroa.certificates.flow.targets import TargetSet
from certroa.errors import ConfigError
from certroa.settings.flow import FlowSettings
from certroa.systems.interval import Interval

REASONS = ("active", "entered", "width", "domain", "stalled", "steps", "time")
ACTIVE, ENTERED, WIDTH, DOMAIN, STALLED, STEPS, TIME = range(len(REASONS))


@dataclass
class FlowOutcome:
    """Per-box results of `integrate` (all `(m,)` unless noted).

    Attributes:
        reason: index into `REASONS` (1 = entered: the box is proven).
        t: time of entry (or of the stop), the float sum of the steps (s).
        steps: accepted steps.
        target: index of the target entered (-1 if none).
        width: largest edge of the hull at the stop.
        hull_lo, hull_hi: `(m, n)` hull of the final enclosure.
        stretch: `(m, n)` length of the image of each edge of the initial box under the set's linear part at
            the stop, `|C e_j|_2 (hi - lo)_j` (which edge to halve when the box failed).
        trace: per step, if requested: dicts with `idx` (boxes), `t0`, `h`, `Y_lo`, `Y_hi` (a-priori box over
            `[t0, t0 + h]`), `set` (LohnerSet at `t0 + h`), `hull_lo`, `hull_hi`.
    """

    reason: np.ndarray
    t: np.ndarray
    steps: np.ndarray
    target: np.ndarray
    width: np.ndarray
    hull_lo: np.ndarray
    hull_hi: np.ndarray
    trace: list = field(default_factory=list)
    stretch: np.ndarray | None = None

    @property
    def proven(self) -> np.ndarray:
        return self.reason == ENTERED

    def counts(self) -> dict[str, int]:
        return {name: int(np.sum(self.reason == k)) for k, name in enumerate(REASONS) if k}


def _width(hull: Interval) -> np.ndarray:
    return np.max(hull.hi - hull.lo, axis=1)


def integrate(step: TaylorStep, targets: TargetSet, lo: np.ndarray, hi: np.ndarray, settings: FlowSettings,
              trace: bool = False) -> FlowOutcome:
    """Validated integration of the boxes `[lo, hi]` (`(m, n)` each) until each stops (module docstring)."""
    if None in (settings.t_max, settings.width_limit, settings.domain):
        raise ConfigError("integrate needs concrete t_max, width_limit and domain: pass settings.resolve(system)")
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    m, n = lo.shape
    S = LohnerSet.from_boxes(lo, hi)
    reason = np.zeros(m, np.int64)
    t, steps = np.zeros(m), np.zeros(m, np.int64)
    h = np.full(m, float(settings.h0))
    hull = S.hull()
    target = targets.first(S, hull)
    reason[target >= 0] = ENTERED
    out_lo, out_hi = hull.lo.copy(), hull.hi.copy()
    p = step.order
    log: list = []
    while True:
        act = np.flatnonzero(reason == ACTIVE)
        if act.size == 0:
            break
        Sa = S.take(act)
        X = Interval(out_lo[act], out_hi[act])
        w = _width(X)
        reason[act[w > settings.width_limit]] = WIDTH
        reason[act[np.any((X.lo < -settings.domain) | (X.hi > settings.domain), axis=1)]] = DOMAIN
        reason[act[steps[act] >= settings.max_steps]] = STEPS
        reason[act[t[act] >= settings.t_max]] = TIME
        keep = reason[act] == ACTIVE
        act, Sa, X, w = act[keep], Sa.take(keep), Interval(X.lo[keep], X.hi[keep]), w[keep]
        if act.size == 0:
            break
        ha = np.minimum(h[act], np.maximum(settings.t_max - t[act], settings.h_min))
        Y, ok = step.apriori(X, ha)
        while not ok.all():
            bad = np.flatnonzero(~ok)
            ha[bad] *= 0.5
            dead = bad[ha[bad] < settings.h_min]
            reason[act[dead]] = STALLED
            ok[dead] = True  # no retry for these
            retry = bad[ha[bad] >= settings.h_min]
            if retry.size:
                Yr, okr = step.apriori(Interval(X.lo[retry], X.hi[retry]), ha[retry])
                Y.lo[retry], Y.hi[retry] = Yr.lo, Yr.hi
                ok[retry] = okr
        keep = reason[act] == ACTIVE
        act, Sa, X, Y, w, ha = (act[keep], Sa.take(keep), Interval(X.lo[keep], X.hi[keep]),
                                Interval(Y.lo[keep], Y.hi[keep]), w[keep], ha[keep])
        if act.size == 0:
            continue
        new, zrad = step.advance(Sa, X, Y, ha)
        S.put(act, new)
        t0 = t[act].copy()
        t[act] += ha
        steps[act] += 1
        nh = new.hull()
        out_lo[act], out_hi[act] = nh.lo, nh.hi
        hit = targets.first(new, nh)
        target[act] = hit
        reason[act[hit >= 0]] = ENTERED
        tol = settings.rel_tol * _width(nh) + settings.abs_tol
        with np.errstate(divide="ignore", invalid="ignore"):
            factor = np.where(zrad > 0, 0.9 * (tol / zrad) ** (1.0 / p), 2.0)
        if p == 1:  # the order-1 remainder h f(Y) is the whole motion, not an error to control: keep h
            factor = np.ones_like(factor)
        h[act] = np.minimum(ha * np.clip(np.nan_to_num(factor, nan=0.3), 0.3, 2.0), settings.h_max)
        if trace:
            log.append({"idx": act.copy(), "t0": t0, "h": ha.copy(), "Y_lo": Y.lo.copy(), "Y_hi": Y.hi.copy(),
                        "set": new, "hull_lo": nh.lo.copy(), "hull_hi": nh.hi.copy()})
    width = np.max(out_hi - out_lo, axis=1)
    stretch = np.linalg.norm(S.C, axis=1) * (S.r0_hi - S.r0_lo)
    return FlowOutcome(reason, t, steps, target, width, out_lo, out_hi, log, stretch)
