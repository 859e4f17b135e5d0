"""`ExpansionSettings`: every number of the probabilistic expansion (paper Sections III-C, III-D).

Two presets (`preset` records which one a run started from):

* `default` (certroa's): labels along stable *and* unstable trajectories, ARD kernel, the projected (sparse)
  posterior of all the data, frontier acquisition in the whole box with a variance-reduction batch
  (`certroa.active.acquisition`), core samples on the core's boundary.  Measured in
  `benchmarks/results/expansion.md`.
* `paper` (`ExpansionSettings.paper()`, or `preset = "paper"` in a case file's `[expansion]` table): the paper's
  method as written: isotropic SE kernel, exact GP on at most `max_points` points, inheritance from stable
  trajectories only, UGFS (eqs. fitness, rankweight, probe, bandwidth) with the `d_div` batch rule.  The paper's
  numbers (Section IV of the paper, docs/model.md) beta = 3, N_a = 50, N_m = 40, q = 0.1, xi = 0.85,
  eps_sigma = 0.05, d_div = 0.15 are in both; gamma is 0.9 on the paper's 0/1 label and 0.1 on the default's
  entry-time scale (`certroa.active.targets`).

Lengths: `domain_scale`, `far_scale` and `lengthscale_bounds` are multiples of the case's evaluation window
half-width `w` (`System.evaluation.window`), so the defaults carry over to a case file with another window;
`thin_radius` and `d_div` are in state units (the paper's `d_div`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import ClassVar, Literal

from certroa.settings.base import Settings, ranged

Preset = Literal["default", "paper"]

#: what `preset = "paper"` sets (every other field keeps its default)
PAPER = {"preset": "paper", "target": "label", "gamma": 0.9, "acquisition": "ugfs", "surrogate": "exact",
         "lengthscale_bounds": (0.02, 1.0),
         "ard": False, "n_traj_unstable": 0, "n_core_boundary": 0, "max_points": 1500}


@dataclass(frozen=True)
class ExpansionSettings(Settings):
    """Settings of the GP expansion loop, the explorer and the LCB readout.

    Attributes:
        preset: `default` or `paper` (module docstring); only a record: the fields below are what runs.
        beta, gamma: LCB readout `mu - beta sigma >= gamma` (paper presets 3, 0.9 on the 0/1 label); gamma is on
            the target's scale (`entry_time`: y in [-1, 1], the ROA boundary at y = 0).
        target: what the GP regresses: `label` (0/1, paper) or `entry_time` (the signed Zubov-type transform of
            the oracle's decision time, `certroa.active.targets`).
        unstable_time: how the `entry_time` target times an unstable trajectory: `far_exit` (when it last left
            the far box `[-r, r]^n`; a `horizon` verdict's decision time T_max made its target ~0, no negative
            evidence) or `decision` (the oracle's decision time, sessions 4-5); `certroa.active.targets`.
        unstable_scale: the time scale of the `entry_time` target's unstable side: `stable` (the stable side's
            tau, sessions 4-9, default) or `own` (the median time of the unstable queries, so both sides of the
            boundary carry comparable targets; session 9: Case II box coverage 0.53 -> 0.73 but 86 unstable of
            25 000 audit samples instead of 6 (same audit seed), on the same trade-off curve; `certroa.active.targets`).
        unstable_floor: `f` of the `entry_time` target's unstable side, `y = -(f + (1 - f) exp(-T / tau_u))`
            (`certroa.active.targets`): unstable states never read as the boundary's ~0 (where the core reaches
            the ROA boundary, the step from +1 to ~-0 fits to ~1/2 there, above gamma, and the readout claimed a
            band beyond the boundary).  Default 0.5 (session 10): Case I audit 23 / 38 -> 0 / 0 unstable of 25 000
            (seeds 0 / 1, coverage 0.993 kept), Case II 6 -> 3, Case III 52 -> 11, generic 2-D (Van der Pol) 0
            false inclusion; the price, Case II box coverage 0.628 -> 0.545.  0: none (sessions 4-9).
        acquisition: `frontier` (n-D frontier batch, `certroa.active.acquisition`) or `ugfs` (the paper's search).
        n_archive (N_a), n_probes (N_m), q, xi, eps_sigma, d_div, iterations, n_init_probes: UGFS (Section III-D;
            `iterations` rounds of N_m probes per round from `n_init_probes` uniform seeds plus the positives).
            `eps_sigma` is also the stop rule's level for the frontier acquisition.
        n_candidates: uniform box samples the frontier acquisition scores per round.
        edge_share, edge_band: the share of each frontier batch queried at the readout's edge from inside
            (pointwise claimed states with `gamma <= mu - beta sigma < gamma + edge_band sigma`, largest sigma
            first; `certroa.active.acquisition`), so claims made by extrapolation meet a label; 0: none (the
            frontier rule alone, sessions 4-9, default).  Session 10, 0.3: Case II audit 2 of 25 000 (box coverage
            0.622 against 0.628), Case I 32 against 23, so not the default.
        alpha: fixed GP observation noise = soft-label margin of eq. (gpmean); small alpha lets oracle labels
            dominate the pseudo-labels and lets sigma collapse near data (sensitivity study in
            `benchmarks/results/expansion.md`).
        surrogate: `sparse` (projected posterior of every data point through `inducing` inducing states) or
            `exact` (exact GP, data capped at `max_points`).
        ard: one kernel length scale per coordinate.
        inducing: inducing states of the sparse posterior (farthest-point choice, queries first); also the size of
            the MLL fit's subset.  Cost per readout evaluation grows as `inducing^2`.
        batch (N_b): oracle queries per round.
        n_traj (N_traj): points subsampled, evenly in arc length, along each stable trajectory (inherited, free).
        n_traj_unstable: the same along each unstable trajectory (points of an unstable path are unstable); those
            beyond the far box are dropped, so most of a diverging path's points are lost: 100 leaves more of them
            next to the boundary than 30 (a development choice, not separately measured in
            benchmarks/results/expansion.md).
        q_s (Q_s): consecutive rounds with `max J < eps_sigma` that stop the loop (eq. stop).
        min_rounds: rounds with queries before the stop rule may fire (first-fit guard).
        budget: oracle query budget (a query = one simulated initial state; inherited points are free).
        domain_scale: the search domain `Omega_sr = [-s, s]^n`, `s = domain_scale * w`.
        n_core: uniform positive samples of the verified core for D_0 (plus the SEP).
        n_core_boundary: positives just inside the core's boundary (its exit along random rays): the readout's
            segments start there, so the LCB must clear the level there.
        n_far, far_scale: negative pseudo-labels on the surface of `[-r, r]^n`, `r = far_scale * w` (outside
            Omega_sr); inherited points beyond that box are dropped.
        thin_radius, max_points: exact surrogate only: an inherited point closer than `thin_radius` to a point
            already in the data is dropped, then the data are capped at `max_points` (densest inherited first).
        lengthscale_bounds (in units of w), outputscale_bounds: box constraints of the MLL refit.  The lower bound
            0.1 w matters most: with dense labels next to the boundary the MLL shrinks the length scales to follow
            the steep target there (to 0.05 w in Case I), sigma then rises everywhere between the data and the
            readout shrinks (Case I, 50 queries, seed 0: 0.92 coverage with 0.02 w, 0.98 with 0.1 w;
            benchmarks/results/expansion.md).
        fit_iters, fit_lr: Adam iterations and step of the first MLL fit.
        refit_iters: Adam iterations of each later refit (warm-started from the last fit); 0: `fit_iters` (as
            before session 8, the default).  The fit is most of a round's cost (Van der Pol: 89 % at 60 per refit
            with gpytorch's autograd; the closed-form gradient of session 11, `certroa.active.mll_fit`, makes a fit
            3.3-3.6x cheaper with the same result); 15 cuts a 2-D round 3x (Van der Pol: 118 queries in 57 CPU s,
            coverage 0.94) and Case II's expansion 2x, but Case I then stops at 18 queries with 0.54 %
            false inclusion (60: 50 queries, 0.05 %; benchmarks/results/expansion.md session 8), so it is not the
            default.
        history_every, history_samples: every this many rounds (and at the last) the history measures the readout
            on `history_samples` uniform points per slice and of the box (the coverage-against-queries curve);
            other rounds record None.
        readout_max_depth: bisection depth of the readout's segment certification.
        seed: seeds every random step of the loop.
    """

    table: ClassVar[str] = "expansion"

    preset: Preset = "default"
    beta: float = ranged(3.0, gt=0)
    gamma: float = ranged(0.1, gt=0, lt=1)
    target: Literal["label", "entry_time"] = "entry_time"
    unstable_time: Literal["far_exit", "decision"] = "far_exit"
    unstable_scale: Literal["own", "stable"] = "stable"
    unstable_floor: float = ranged(0.5, ge=0, lt=1)
    acquisition: Literal["frontier", "ugfs"] = "frontier"
    n_archive: int = ranged(50, ge=2)
    n_probes: int = ranged(40, gt=0)
    q: float = ranged(0.1, gt=0)
    xi: float = ranged(0.85, gt=0, lt=1)
    eps_sigma: float = ranged(0.05, gt=0)
    d_div: float = ranged(0.15, ge=0)
    iterations: int = ranged(25, gt=0)
    n_init_probes: int = ranged(2000, ge=0)
    n_candidates: int = ranged(20_000, gt=0)
    edge_share: float = ranged(0.0, ge=0, le=1)
    edge_band: float = ranged(1.0, gt=0)
    alpha: float = ranged(1e-4, gt=0)
    surrogate: Literal["sparse", "exact"] = "sparse"
    ard: bool = True
    inducing: int = ranged(1000, ge=2)
    batch: int = ranged(10, gt=0)
    n_traj: int = ranged(150, ge=0)
    n_traj_unstable: int = ranged(100, ge=0)
    q_s: int = ranged(2, gt=0)
    min_rounds: int = ranged(1, ge=0)
    budget: int = ranged(220, gt=0)
    domain_scale: float = ranged(1.0, gt=0)
    n_core: int = ranged(30, ge=0)
    n_core_boundary: int = ranged(200, ge=0)
    n_far: int = ranged(40, ge=0)
    far_scale: float = ranged(1.5, gt=0)
    thin_radius: float = ranged(0.03, ge=0)
    max_points: int = ranged(1500, gt=0)
    lengthscale_bounds: tuple[float, float] = ranged((0.1, 1.0), gt=0)
    outputscale_bounds: tuple[float, float] = ranged((0.05, 4.0), gt=0)
    fit_iters: int = ranged(60, gt=0)
    fit_lr: float = ranged(0.05, gt=0)
    refit_iters: int = ranged(0, ge=0)
    history_every: int = ranged(1, gt=0)
    history_samples: int = ranged(2000, ge=0)
    readout_max_depth: int = ranged(14, ge=0)
    seed: int = 0

    @classmethod
    def paper(cls, **overrides) -> "ExpansionSettings":
        """The paper's method (module docstring), with `overrides` on top."""
        return cls(**{**PAPER, **overrides})

    def override(self, **overrides) -> "ExpansionSettings":
        """As `Settings.override`; `preset=` first sets that preset's values (those of `PAPER` for "paper", the
        defaults for "default"), then the other overrides."""
        preset = overrides.get("preset")
        if preset is not None and preset != self.preset:
            defaults = {f.name: f.default for f in fields(self)}
            base = {k: (PAPER[k] if preset == "paper" else defaults[k]) for k in PAPER}
            overrides = {**base, **{k: v for k, v in overrides.items() if v is not None}}
        return super().override(**overrides)

    @classmethod
    def _read(cls, table: dict, problems: list[str], **context) -> dict:
        if table.get("preset") == "paper":  # the paper's values under what the table sets itself
            table = {**PAPER, **table}
        if "slice_probes" in table:
            table.pop("slice_probes")
            problems.append("[expansion] slice_probes was removed: queries are no longer placed on the evaluation "
                            "slice planes (the readout is one set in the whole state space); delete the key")
        return table

    def _relations(self) -> list[str]:
        out = []
        if self.far_scale <= self.domain_scale:
            out.append(f"far_scale ({self.far_scale}) must exceed domain_scale ({self.domain_scale}) so the "
                       "pseudo-negatives lie outside the search domain")
        for name in ("lengthscale_bounds", "outputscale_bounds"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                out.append(f"{name} must be (lo, hi) with lo < hi, got {(lo, hi)}")
        return out
