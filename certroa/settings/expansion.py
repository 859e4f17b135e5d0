"""`ExpansionSettings`: every number of the probabilistic expansion (paper Sections III-C, III-D).

Paper presets (Section IV of the paper, docs/model.md): beta = 3, gamma = 0.9, N_a = 50, N_m = 40, q = 0.1, xi = 0.85,
eps_sigma = 0.05, d_div = 0.15.  The paper leaves the rest open; certroa's choices are documented
field by field below.  Lengths are in the SEP-shifted state units; `domain_scale` and `far_scale`
are multiples of the case's evaluation window half-width `w` (`System.evaluation.window`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from certroa.settings.base import Settings, ranged


@dataclass(frozen=True)
class ExpansionSettings(Settings):
    """Settings of the GP expansion loop, the UGFS explorer and the LCB readout.

    Attributes:
        beta, gamma: LCB readout `mu - beta sigma >= gamma` (paper presets 3, 0.9).
        n_archive (N_a), n_probes (N_m), q, xi, eps_sigma, d_div: UGFS presets of Section III-D.
        alpha: fixed GP observation noise = soft-label margin of eq. (gpmean).  It decides most of the
            outcome: small alpha lets oracle labels dominate the pseudo-labels and
            lets sigma collapse near data.  1e-4 is the default (best in Case I of the sensitivity study in
            `benchmarks/results/expansion.md`); the 4-D and 6-D cases did better with 1e-5.
        batch (N_b): oracle queries per round.
        n_traj (N_traj): points subsampled, equally spaced in time, along each stable trajectory (not given
            by the paper; 150: the LCB readout needs sigma <= (1 - gamma)/beta, i.e. dense labels inside the
            ROA, and inherited points are free; on Case I at 50 queries 150 gave 64.7 % against 42.9 % for 40,
            with a steadier curve, benchmarks/RESULTS.md).
        q_s (Q_s): consecutive rounds with `max J < eps_sigma` that stop the loop (eq. stop).
        min_rounds: rounds with queries that must happen before the stop rule may fire (guards the
            first-fit pitfall: a first fit with a huge length scale makes every J tiny).
        iterations: UGFS iterations (each N_m probes) per round.
        n_init_probes: uniform samples of Omega_sr that, with the current positives, seed the archive.
        slice_probes: fraction of those seeds drawn on the evaluation slice planes (`system.evaluation.slices`,
            the other coordinates 0) instead of the whole box: the queries then concentrate where the ROA
            is read out and reported.  0 = the paper's search over the whole Omega_sr.  0.5 keeps half of the
            search on the whole box; measured on Case III (220 queries, quadratic core): 14.1 % (0), 18.8 %
            (0.5), 20.5 % (1.0) mean slice ROA (benchmarks/RESULTS.md).  No effect when n = 2.
        budget: oracle query budget (a query = one simulated initial state; inherited points are free).
        domain_scale: the search domain Omega_sr is the box `[-s, s]^n`, `s = domain_scale * w`, so it
            covers every evaluation slice window; probes outside are radially projected onto it.
        n_core: positive samples drawn from the verified core for D_0.
        n_far, far_scale: negative pseudo-labels on the surface of the box `[-r, r]^n`,
            `r = far_scale * w`, i.e. just outside Omega_sr (see `initial_data.far_field`).
        thin_radius: an inherited point closer than this to a point already in the data is dropped;
            the data set is then capped at `max_points` (oldest inherited points thinned first).
        lengthscale_bounds, outputscale_bounds: box constraints of the MLL refit (the upper length
            scale bound is the other half of the first-fit guard).
        fit_iters, fit_lr: Adam iterations and step of each MLL refit (warm-started from the last fit).
        readout_base, readout_depth: the readout's quadtree on each slice plane starts from
            `base x base` cells of `[-s, s]^2` and splits undecided cells `depth` times (raster
            `base 2^depth` per axis; 32, 3 -> 256, cells of 2s/256).
        history_every: the per-round ROA size of the history is computed (same raster as the readout)
            every this many rounds and at the last round; other rounds record None.  It is the costly
            part of a round (a rigorous readout of every slice).
        readout_max_depth: bisection depth of the radial rule for states off every slice plane.
        seed: seeds every random step of the loop.
    """

    table: ClassVar[str] = "expansion"

    beta: float = ranged(3.0, gt=0)
    gamma: float = ranged(0.9, gt=0, lt=1)
    n_archive: int = ranged(50, ge=2)
    n_probes: int = ranged(40, gt=0)
    q: float = ranged(0.1, gt=0)
    xi: float = ranged(0.85, gt=0, lt=1)
    eps_sigma: float = ranged(0.05, gt=0)
    d_div: float = ranged(0.15, ge=0)
    alpha: float = ranged(1e-4, gt=0)
    batch: int = ranged(5, gt=0)
    n_traj: int = ranged(150, ge=0)
    q_s: int = ranged(2, gt=0)
    min_rounds: int = ranged(1, ge=0)
    iterations: int = ranged(25, gt=0)
    n_init_probes: int = ranged(2000, ge=0)
    slice_probes: float = ranged(0.5, ge=0, le=1)
    budget: int = ranged(220, gt=0)
    domain_scale: float = ranged(1.0, gt=0)
    n_core: int = ranged(30, ge=0)
    n_far: int = ranged(40, ge=0)
    far_scale: float = ranged(1.5, gt=0)
    thin_radius: float = ranged(0.03, ge=0)
    max_points: int = ranged(1500, gt=0)
    lengthscale_bounds: tuple[float, float] = ranged((0.02, 1.0), gt=0)
    outputscale_bounds: tuple[float, float] = ranged((0.05, 4.0), gt=0)
    fit_iters: int = ranged(60, gt=0)
    fit_lr: float = ranged(0.05, gt=0)
    readout_base: int = ranged(32, gt=0)
    readout_depth: int = ranged(3, ge=0)
    history_every: int = ranged(1, gt=0)
    readout_max_depth: int = ranged(14, ge=0)
    seed: int = 0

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
