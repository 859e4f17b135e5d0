"""`FlowSettings` (the `[flow]` table): every number that changes what the flow certifier proves.

Budgets are counts (boxes, steps, rounds) and simulated seconds, never wall-clock seconds, so a certificate does
not depend on the machine.  Fields left None are resolved per system by `FlowSettings.resolve` (scale-free, no
case is special): the horizon from the oracle's rule, the width and domain limits from the evaluation window,
and the subdivision budget (`grid`, `max_depth`, `max_boxes`) from the state dimension n (`DEFAULTS_BY_DIMENSION`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar, Literal

from certroa.settings.base import Settings, ranged

# per state dimension n (the largest key <= n applies): the slice grid, the quadtree depth and the total box
# budget.  Sized so that a default `certroa run` with flow fits 3 / 10 / 20 minutes at n = 2 / 4 / 6 on a 2-core
# machine (CPU seconds measured under load, benchmarks/results/flow.md): flow gets about 1.5 / 3 / 4 CPU minutes
# beside the other methods (measured, session 9: Case II 92 % and Case III 38 % of the true slice ROA; session 10,
# hessian_pieces 2: Case III 44 %, Case II 94 %).  The cost of a
# box-step grows with n (about 15 / 30 / 55 us at n = 2 / 4 / 6) and so do the flow times; at n >= 10 the
# verifiers are skipped (certificates/budget.py), K is the SEP ellipsoid and flows are long: a coarse grid (16
# roots a slice) and a small budget keep a 10-unit network's run affordable (it proves little there).
# `budget_order` (default "probe"): "progress" at n = 3-4, where the last round's budget covers most of its cells
# (session 11, Case II: 94.08 % at 40 000 boxes and 2.62 M box-steps, against 94.06 % at 50 000 and 3.39 M in the
# probe order); at n = 6 it starves the hard slice planes (Case III, three planes: 44.7 against 45.9 %)
DEFAULTS_BY_DIMENSION = {
    1: {"grid": 8, "max_depth": 7, "max_boxes": 60_000},
    3: {"grid": 8, "max_depth": 6, "max_boxes": 40_000, "budget_order": "progress"},
    5: {"grid": 8, "max_depth": 5, "max_boxes": 60_000},
    10: {"grid": 4, "max_depth": 2, "max_boxes": 3_000},
}
WIDTH_PER_WINDOW = 0.625    # width_limit = 0.5 for a window of 0.8
DOMAIN_PER_WINDOW = 6.25    # domain = 5.0 there (the oracle's default divergence radius)


@dataclass(frozen=True)
class FlowSettings(Settings):
    """Settings of the validated integrator and of the subdivision.

    Integrator (one validated Taylor step, `certificates/flow/step.py`, `step2.py`):
        order: Taylor order p (1 for fields that are only Lipschitz; 2-6 otherwise).
        degree: degree of the set's dependence on the initial state that is carried exactly: 2 (the
            second-order step `step2.py`; needs order >= 2) or 1 (the first-order doubleton `step.py`); None
            (default) resolves to 2 for order >= 2 and 1 for order 1 (the resolved value is stored).
        h0: first step size tried (s); h_max, h_min: step-size limits (a box whose a-priori enclosure fails
            below h_min stops with reason `stalled`).
        rel_tol, abs_tol: target radius of the Taylor remainder per step, `rel_tol * width + abs_tol`
            (width = largest edge of the enclosure's box hull); steps adapt to it, per box.
        hessian_pieces: k in (1, 2, 4, 8): the Lagrange remainder's Hessian is enclosed on k nested sub-hulls
            `xhat + (j/k) (X - xhat)` (`step2.hessian_radius_term`; 1: the whole hull only).  Default 2, from
            the default runs of session 10 with k = 2 and k = 1 on the same machine and day: Case III flow 44.0
            against 37.3 % of the true slice ROA (flow stage 636 against 508 CPU s, the whole run 24:41 against
            25:28 wall), Case II 94.1 against 93.1 % (243 against 206 CPU s; 14:15 against 14:25).
        apriori_iters: Picard iterations tried before the step is halved; apriori_inflate: relative
            inflation of the first guess of the a-priori box.
        backend: interval evaluation of the Taylor tapes: "auto" (compiled C when a compiler works, else
            numpy), "c" or "numpy" (`ctape.py`; the same rules, enclosures equal up to a few ulps).
    Stops (per box; None: resolved per system by `resolve`):
        t_max: simulated seconds (None: the oracle's horizon, `OracleSettings.from_system`, set by the slowest
            decay rate); max_steps: steps per box; width_limit: largest edge of the enclosure's box hull (None:
            `WIDTH_PER_WINDOW * window`); domain: the enclosure must stay in `[-domain, domain]^n` (None:
            `DOMAIN_PER_WINDOW * window`).
    Subdivision (`certificates/flow/certify.py`):
        window: half-width of the slice windows and of the window box (None: the case's evaluation window).
        grid: initial cells per axis of each slice plane (None: by dimension, `DEFAULTS_BY_DIMENSION`);
            max_depth: halvings of each axis below that (None: by dimension); split_rule: how a failed cell is
            split: "all" (every splittable axis at once, a quadtree on a plane, a 2^n-tree on the window box)
            or "stretch" (bisect the splittable axis whose image under the flow's linear part was longest: a
            k-d tree, two children; it pays on window boxes in high n, where "all" makes 2^n children).
        budget_order: which cells of the round in which the box budget ends are integrated
            (`certify.budget_order`): "probe" (the shortest probe flows of the cells' centres first), "progress"
            (the children of the parents whose enclosure survived the largest share of the parent's probe flow
            first) or "fair" (that order within each slice plane / family, each cut at the same fraction of its
            cells); None: by dimension (`DEFAULTS_BY_DIMENSION`, "probe" where not named).
        off_plane: half-width of slice boxes in the other coordinates (> 0: proven sets have volume in n-D).
        point_width, point_depth: half-width of the first box around a requested point, and how many halvings
            are tried after it fails.
        box_grid, box_depth: initial cells per axis and levels of the 2^n-tree on the window box.
        window_box: `certroa run`'s flow method also runs that 2^n-tree (off by default: measured on Case II,
            n = 4, 15 000 boxes of edges 0.1-0.025 proved no volume outside K, every enclosure spreading past
            `width_limit`; only boxes of edge ~0.01 or less enter, far too many to fill a 4-D window,
            benchmarks/results/flow.md; the slice boxes alone prove little volume).
        max_boxes: boxes integrated in all, over every round (None: by dimension); chunk: boxes per integrator
            call (results do not depend on it).
        chain: use boxes proven in earlier rounds as targets.
        tiling: with chain, the window tree's proven cells also count as one set (an enclosure may straddle
            several of them, `certificates/flow/tiling.py`).
        probe: skip cells whose centre's float trajectory (`probe.py`) does not reach K within t_max (steers
            work only; False integrates every cell).
    """

    table: ClassVar[str] = "flow"

    order: int = ranged(4, ge=1, le=8)
    degree: int | None = ranged(None, ge=1, le=2)
    h0: float = ranged(0.05, gt=0)
    h_max: float = ranged(0.5, gt=0)
    h_min: float = ranged(1e-5, gt=0)
    rel_tol: float = ranged(1e-4, ge=0)
    abs_tol: float = ranged(1e-10, gt=0)
    hessian_pieces: Literal[1, 2, 4, 8] = 2
    apriori_iters: int = ranged(3, ge=1)
    apriori_inflate: float = ranged(0.1, gt=0)
    backend: Literal["auto", "c", "numpy"] = "auto"
    t_max: float | None = ranged(None, gt=0)
    max_steps: int = ranged(4000, ge=1)
    width_limit: float | None = ranged(None, gt=0)
    domain: float | None = ranged(None, gt=0)
    window: float | None = ranged(None, gt=0)
    grid: int | None = ranged(None, ge=1)
    max_depth: int | None = ranged(None, ge=0)
    split_rule: Literal["all", "stretch"] = "all"
    budget_order: Literal["probe", "progress", "fair"] | None = None
    off_plane: float = ranged(1e-3, gt=0)
    point_width: float = ranged(0.02, gt=0)
    point_depth: int = ranged(3, ge=0)
    box_grid: int = ranged(4, ge=1)
    box_depth: int = ranged(2, ge=0)
    window_box: bool = False
    max_boxes: int | None = ranged(None, ge=1)
    chunk: int = ranged(2048, ge=1)
    chain: bool = True
    tiling: bool = True
    probe: bool = True

    def __post_init__(self):
        super().__post_init__()
        if self.degree is None:  # frozen: resolved once, here
            object.__setattr__(self, "degree", 2 if self.order >= 2 else 1)

    def _relations(self) -> list[str]:
        out = []
        if self.degree == 2 and self.order < 2:
            out.append(f"degree 2 needs order >= 2, got order {self.order} (set degree = 1 or a higher order)")
        if not self.h_min <= self.h0 <= self.h_max:
            out.append(f"need h_min <= h0 <= h_max, got {self.h_min}, {self.h0}, {self.h_max}")
        return out

    @property
    def resolved(self) -> bool:
        return None not in (self.t_max, self.width_limit, self.domain, self.window, self.grid, self.max_depth,
                            self.max_boxes, self.budget_order)

    def resolve(self, system) -> "FlowSettings":
        """A copy with every None that depends on the system filled in (class docstring)."""
        from certroa.settings.oracle import OracleSettings

        n = int(system.n)
        dims = sorted(DEFAULTS_BY_DIMENSION)
        by_n = DEFAULTS_BY_DIMENSION[max([d for d in dims if d <= n], default=dims[0])]
        w = float(self.window if self.window is not None else system.evaluation.window)
        t_max = self.t_max if self.t_max is not None else float(OracleSettings.from_system(system).t_max)
        return replace(self, window=w, t_max=t_max,
                       width_limit=self.width_limit if self.width_limit is not None else WIDTH_PER_WINDOW * w,
                       domain=self.domain if self.domain is not None else DOMAIN_PER_WINDOW * w,
                       grid=self.grid if self.grid is not None else by_n["grid"],
                       max_depth=self.max_depth if self.max_depth is not None else by_n["max_depth"],
                       max_boxes=self.max_boxes if self.max_boxes is not None else by_n["max_boxes"],
                       budget_order=self.budget_order if self.budget_order is not None else by_n.get(
                           "budget_order", "probe"))

    def replace(self, **changes) -> "FlowSettings":
        """A checked copy with `changes`; a new order without a degree resolves the degree anew."""
        if "order" in changes and "degree" not in changes:
            changes["degree"] = None
        return replace(self, **changes)
