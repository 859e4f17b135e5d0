"""`FlowSettings`: every number that changes what the flow certifier proves (written into the region's evidence).

Budgets are counts (boxes, steps, rounds) and simulated seconds, never wall-clock seconds, so a certificate does
not depend on the machine.  The lead moves this class to `certroa/settings/flow.py` after the layout refactor.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

from certroa.errors import ConfigError

# per state dimension n (the largest key <= n applies): the slice quadtree depth and the total box budget, sized
# for about 2 / 5 / 10 CPU minutes on the paper cases (benchmarks/results/flow.md); the cost of a box-step grows
# with n (about 15 / 30 / 55 us at n = 2 / 4 / 6 here) and so does the flow time
DEFAULTS_BY_DIMENSION = {
    1: {"max_depth": 7, "max_boxes": 60_000},
    3: {"max_depth": 6, "max_boxes": 80_000},
    5: {"max_depth": 5, "max_boxes": 150_000},
}
WIDTH_PER_WINDOW = 0.625    # width_limit = 0.5 on the paper cases' window 0.8
DOMAIN_PER_WINDOW = 6.25    # domain = 5.0 there (the oracle's divergence radius)


@dataclass(frozen=True)
class FlowSettings:
    """Settings of the validated integrator and of the subdivision.

    Integrator (one validated Taylor step, `step.py`, `step2.py`):
        order: Taylor order p (1 for fields that are only Lipschitz; 2-6 otherwise).
        degree: degree of the set's dependence on the initial state that is carried exactly: 2 (the
            second-order step `step2.py`; needs order >= 2) or 1 (the first-order doubleton `step.py`); None
            (default) resolves to 2 for order >= 2 and 1 for order 1 (the resolved value is recorded).
        h0: first step size tried (s); h_max, h_min: step-size limits (a box whose a-priori enclosure fails
            below h_min stops with reason `stalled`).
        rel_tol, abs_tol: target radius of the Taylor remainder per step, `rel_tol * width + abs_tol`
            (width = largest edge of the enclosure's box hull); steps adapt to it, per box.
        apriori_iters: Picard iterations tried before the step is halved; apriori_inflate: relative
            inflation of the first guess of the a-priori box.
        backend: interval evaluation of the Taylor tapes: "auto" (compiled C when a compiler works, else
            numpy), "c" or "numpy" (`ctape.py`; the same rules, enclosures equal up to a few ulps).
    Stops (per box; None values are resolved per system by `resolve`, scale-free):
        t_max: simulated seconds (None: the oracle's horizon, `OracleSettings.for_system`, set by the slowest
            decay rate); max_steps: steps per box; width_limit: largest edge of the enclosure's box hull (None:
            `WIDTH_PER_WINDOW * window`); domain: the enclosure must stay in `[-domain, domain]^n` (None:
            `DOMAIN_PER_WINDOW * window`).
    Subdivision (`certify.py`):
        window: half-width of the slice windows and of the window box (None: the case's evaluation window).
        grid: initial cells per axis of each slice plane (and of the window box); max_depth: halvings of each
            axis below that; split_rule: how a failed cell is split: "all" (default: every splittable axis at
            once, a quadtree on a plane, a 2^n-tree on the window box) or "stretch" (bisect the splittable axis
            whose image under the flow's linear part was longest: a k-d tree, two children; measured on Case II
            x1,x3 to depth 4: the same 85.1 % with 4760 boxes against 4542, 20 % more CPU; it pays on window
            boxes in high n, where "all" makes 2^n children); off_plane:
            half-width of slice boxes in the other coordinates (> 0: proven sets have
            volume in n-D).
        point_width, point_depth: half-width of the first box around a requested point, and how many halvings
            are tried after it fails.
        box_grid, box_depth: initial cells per axis and levels of the 2^n-tree on the window box.
        max_boxes: boxes integrated in all, over every round; chunk: boxes per integrator call (results do
            not depend on it).
        chain: use boxes proven in earlier rounds as targets.
        probe: skip cells whose centre's float trajectory (`probe.py`) does not reach K within t_max (steers
            work only; False integrates every cell).
    """

    order: int = 4
    degree: int | None = None
    h0: float = 0.05
    h_max: float = 0.5
    h_min: float = 1e-5
    rel_tol: float = 1e-4
    abs_tol: float = 1e-10
    apriori_iters: int = 3
    apriori_inflate: float = 0.1
    backend: str = "auto"
    t_max: float | None = None
    max_steps: int = 4000
    width_limit: float | None = None
    domain: float | None = None
    window: float | None = None
    grid: int = 8
    max_depth: int = 5
    split_rule: str = "all"
    off_plane: float = 1e-3
    point_width: float = 0.02
    point_depth: int = 3
    box_grid: int = 4
    box_depth: int = 2
    max_boxes: int = 200_000
    chunk: int = 2048
    chain: bool = True
    probe: bool = True

    def __post_init__(self):
        if not (isinstance(self.order, int) and 1 <= self.order <= 8):
            raise ConfigError(f"order must be an integer in 1..8, got {self.order!r}")
        if self.degree is None:
            object.__setattr__(self, "degree", 2 if isinstance(self.order, int) and self.order >= 2 else 1)
        if self.degree not in (1, 2) or (self.degree == 2 and self.order < 2):
            raise ConfigError(f"degree must be 1 or 2 (2 needs order >= 2), got degree={self.degree!r}, "
                              f"order={self.order}")
        if not (0 < self.h_min <= self.h0 <= self.h_max):
            raise ConfigError(f"need 0 < h_min <= h0 <= h_max, got {self.h_min}, {self.h0}, {self.h_max}")
        if not (self.rel_tol >= 0 and self.abs_tol > 0):
            raise ConfigError(f"need rel_tol >= 0 and abs_tol > 0, got {self.rel_tol}, {self.abs_tol}")
        if self.backend not in ("auto", "c", "numpy"):
            raise ConfigError(f"backend must be 'auto', 'c' or 'numpy', got {self.backend!r}")
        if not (self.apriori_iters >= 1 and self.apriori_inflate > 0):
            raise ConfigError("apriori_iters must be >= 1 and apriori_inflate > 0")
        if not all(v is None or v > 0 for v in (self.t_max, self.width_limit, self.domain)) or self.max_steps < 1:
            raise ConfigError("t_max, max_steps, width_limit and domain must be positive (or None: resolved)")
        if self.window is not None and not self.window > 0:
            raise ConfigError(f"window must be positive or None, got {self.window}")
        if not (self.grid >= 1 and self.max_depth >= 0 and self.box_grid >= 1 and self.box_depth >= 0):
            raise ConfigError("grid, box_grid must be >= 1 and max_depth, box_depth >= 0")
        if self.split_rule not in ("stretch", "all"):
            raise ConfigError(f"split_rule must be 'stretch' or 'all', got {self.split_rule!r}")
        if not self.off_plane > 0:
            raise ConfigError(f"off_plane must be > 0 (slice boxes need volume in n-D), got {self.off_plane}")
        if not (self.point_width > 0 and self.point_depth >= 0):
            raise ConfigError("point_width must be > 0 and point_depth >= 0")
        if not (self.max_boxes >= 1 and self.chunk >= 1):
            raise ConfigError("max_boxes and chunk must be >= 1")

    @classmethod
    def for_system(cls, system) -> "FlowSettings":
        """Dimension-aware defaults (budgets in boxes and levels, `DEFAULTS_BY_DIMENSION`), then the case file's
        `[flow]` table on top."""
        n = int(system.n)
        dims = sorted(DEFAULTS_BY_DIMENSION)
        base = DEFAULTS_BY_DIMENSION[max([d for d in dims if d <= n], default=dims[0])]
        table = dict(getattr(system, "settings", {}).get("flow", {}) or {})
        return cls.from_dict({**base, **table})

    @property
    def resolved(self) -> bool:
        return None not in (self.t_max, self.width_limit, self.domain, self.window)

    def resolve(self, system) -> "FlowSettings":
        """A copy with every None that depends on the system filled in (module docstring of the fields)."""
        w = float(self.window if self.window is not None else system.evaluation.window)
        t_max = self.t_max
        if t_max is None:
            from certroa.oracle.settings import OracleSettings

            t_max = float(OracleSettings.for_system(system).t_max)
        return replace(self, window=w, t_max=t_max,
                       width_limit=self.width_limit if self.width_limit is not None else WIDTH_PER_WINDOW * w,
                       domain=self.domain if self.domain is not None else DOMAIN_PER_WINDOW * w)

    @classmethod
    def from_dict(cls, table: dict) -> "FlowSettings":
        """From a case file's `[flow]` table; unknown keys are an error."""
        names = {f.name for f in fields(cls)}
        unknown = set(table) - names
        if unknown:
            raise ConfigError(f"[flow]: unknown key(s) {sorted(unknown)}; allowed: {sorted(names)}")
        return cls(**table)

    def replace(self, **changes) -> "FlowSettings":
        """A copy with `changes`; a new order without a degree resolves the degree anew."""
        if "order" in changes and "degree" not in changes:
            changes["degree"] = None
        return replace(self, **changes)

    def to_dict(self) -> dict:
        return asdict(self)
