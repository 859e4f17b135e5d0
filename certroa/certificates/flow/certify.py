"""`certify_flow`: prove boxes of initial states in the ROA by validated integration into a verified K.

Work proceeds in deterministic rounds.  Round 0 integrates the root cells (slice quadtrees, boxes around requested
points, the window 2^n-tree); each later round integrates the children of the cells that failed, with the boxes
proven in earlier rounds as extra targets (chaining, `FlowSettings.chain`).  Within a round the targets are fixed
and every box is integrated independently (per-box step control), so the result does not depend on the chunking
of a round or on the executor.  The window tree's proven cells also serve as one set (`tiling.py`), so an
enclosure may straddle several of them.  A float probe (`probe.py`) skips cells whose centre does not reach K and stops
splitting cells none of whose children's centres does; it only steers work.

Budgets are counts: `max_boxes` integrated boxes in all, `max_depth` / `point_depth` / `box_depth` levels.  When
the budget ends inside a round, the most promising cells are integrated first (`FlowSettings.budget_order`: the
children of the parents whose enclosures survived the largest share of their probe flow, or the cells whose
centres' probe flows reach K soonest).
"""

from __future__ import annotations

import sys

import numpy as np

from certroa.certificates.cell_pool import integrate_on
from certroa.certificates.flow import cells as cl
from certroa.certificates.flow.integrate import REASONS, integrate
from certroa.certificates.flow.probe import Probe
from certroa.certificates.flow.record import flow_record
from certroa.certificates.flow.region import FlowCertified
from certroa.certificates.flow.step import TaylorStep
from certroa.certificates.flow.step2 import make_step
from certroa.certificates.flow.targets import BoxTarget, TargetSet, require_verified, targets_of
from certroa.certificates.flow.tiling import window_tiling
from certroa.errors import ConfigError
from certroa.settings.flow import FlowSettings


def _slices(system, slices) -> list[tuple[int, int]]:
    if slices is None:
        return []
    if isinstance(slices, str):
        if slices != "all":
            raise ConfigError(f"slices must be 'all', None or a list of coordinate pairs, got {slices!r}")
        return list(system.evaluation.slices)
    pairs = [tuple(int(a) for a in p) for p in slices]
    for a, b in pairs:
        if not (0 <= a < system.n and 0 <= b < system.n and a != b):
            raise ConfigError(f"slice {(a, b)} needs two different coordinates among 0..{system.n - 1}")
    return pairs


def _run_round(step, targets, cells, settings, executor, bar):
    """Integrate the cells in chunks; outcome arrays in cell order."""
    chunks = [(k, min(k + settings.chunk, cells.m)) for k in range(0, cells.m, settings.chunk)]
    if executor is None:
        outs = []
        for a, b in chunks:
            outs.append(integrate(step, targets, cells.lo[a:b], cells.hi[a:b], settings))
            bar.update(b - a)
    else:  # pieces of the round on the executor; the step travels once per worker (certificates/cell_pool.py)
        outs = integrate_on(executor, step, targets, cells.lo, cells.hi, settings, bar=bar)
    keys = ("reason", "t", "steps", "target", "width", "stretch")
    return {k: np.concatenate([getattr(o, k) for o in outs]) if outs else np.zeros(0) for k in keys}


def _split(pending: cl.Cells, failed: np.ndarray, stretch: np.ndarray, max_depth: np.ndarray, rule: str):
    """`(kids, owner)`: the children of the failed cells that may still be split, and each child's parent index
    into `pending` (`rule` "all": every splittable axis at once; "stretch": the splittable axis whose image under
    the flow's linear part was longest, `stretch` `(m, n)`)."""
    if rule == "all":
        idx = np.flatnonzero(failed & (pending.depth < max_depth[pending.family]))
        parents = pending.take(idx)
        kids = cl.children(parents)
        per = np.where(parents.split.any(axis=1), 2 ** parents.split.sum(axis=1), 1)
        return kids, np.repeat(idx, per).astype(np.int64)
    lim = max_depth[pending.family][:, None]
    can = pending.split & (pending.level < lim)
    point = (pending.family == cl.POINT) & (pending.depth < max_depth[pending.family])
    tree = np.flatnonzero(failed & can.any(axis=1) & ~point)
    pts = np.flatnonzero(failed & point)
    axis = np.argmax(np.where(can[tree], stretch[tree], -1.0), axis=1)
    kids = cl.Cells.concat([cl.bisect(pending.take(tree), axis), cl.children(pending.take(pts))], pending.lo.shape[1])
    owner = np.concatenate([np.repeat(tree, 2), pts])
    return kids, owner.astype(np.int64)


def budget_order(tprobe: np.ndarray, progress: np.ndarray, rule: str, group: np.ndarray | None = None) -> np.ndarray:
    """Order in which the cells of a round are integrated when the box budget ends inside it (indices into the
    cells, best first).  "probe": the shortest probe flows first.  "progress": the children of the parents
    whose enclosure survived the largest share of their own probe flow first (`progress` = the parent's stop
    time / the parent's probe time; 0 for cells without an integrated parent), ties by the probe time.  Only
    which cells are integrated changes, never a proof.  "fair": the "progress" order within each group of
    cells (rows of `group`, `(m, k)`: the family and the split axes, so one slice plane is one group), every
    group cut at the same fraction of its cells."""
    if rule == "probe":
        return np.argsort(tprobe, kind="stable")
    order = np.lexsort((tprobe, -progress))
    if group is None or rule == "progress":
        return order
    # "fair": the same order within each group (a slice plane, the points, the window tree), and each group cut
    # at the same fraction of its cells: the budget is not spent on the planes whose flows are easiest
    _, g = np.unique(group, axis=0, return_inverse=True)
    g = g.reshape(-1)[order]
    rank = np.empty(order.size)
    for k in range(int(g.max()) + 1 if g.size else 0):
        at = np.flatnonzero(g == k)
        rank[at] = (np.arange(at.size) + 0.5) / at.size
    return order[np.argsort(rank, kind="stable")]


def certify_flow(system, K, settings: FlowSettings | None = None, *, slices="all", points=None, box: bool = False,
                 executor=None, progress: bool = True, name: str = "flow", step: TaylorStep | None = None
                 ) -> FlowCertified:
    """Boxes proven in the ROA by validated integration into K, united with K.

    Args:
        system: the `System`.
        K: a verified region (`require_verified`): the SEP ellipsoid, a quadratic / neural certificate, a union,
            or an earlier `FlowCertified`.
        settings: `FlowSettings` (default `FlowSettings.from_system`: dimension-aware, the case file's `[flow]`
            table on top); None fields are resolved per system (`FlowSettings.resolve`).
        slices: "all" (the case's evaluation slices), None, or a list of 0-based coordinate pairs: a quadtree on
            each plane, boxes of half-width `off_plane` in the other coordinates.
        points: `(m, n)` states; a box around each (half-width `point_width`, halved up to `point_depth` times).
        box: also a 2^n-tree on the window box `[-w, w]^n` (`box_grid`, `box_depth`).
        executor: any `concurrent.futures.Executor` for the chunks of a round (None: this process).
        progress: tqdm bar (only on a terminal).
        step: the validated step (default `make_step(system, settings)`); a strategy object, so tests can pass
            a mutated one.

    Returns:
        `FlowCertified` of kind `verified`: K united with the proven boxes, with evidence and the `flow` proof
        record (`record.py`; its child is K's record).
    """
    require_verified(K, system)
    if settings is None:
        settings = FlowSettings.from_system(system)
    settings = settings.resolve(system)
    n = system.n
    w = settings.window
    if step is None:
        step = make_step(system, settings)
    core = targets_of(K, system)
    roots = [cl.slice_cells(n, p, w, settings.grid, settings.off_plane) for p in _slices(system, slices)]
    if points is not None:
        P = np.asarray(points, float)
        if P.ndim != 2 or P.shape[1] != n:
            raise ConfigError(f"points must be an (m, {n}) array, got shape {P.shape}")
        roots.append(cl.point_cells(P, settings.point_width))
    if box:
        roots.append(cl.window_cells(n, w, settings.box_grid))
    pending = cl.Cells.concat(roots, n)
    max_depth = np.array([settings.max_depth, settings.point_depth, settings.box_depth])

    prober = Probe(system, K, settings.t_max, settings.domain) if settings.probe else None

    def probe(c: cl.Cells) -> np.ndarray:
        """Probe times of the cells' centres (inf: the centre does not reach K; 0 for all without a probe)."""
        return np.zeros(c.m) if prober is None else prober.times(c.centre)

    tprobe = probe(pending)
    reach = np.isfinite(tprobe)
    promise = np.zeros(pending.m)    # per pending cell: its parent's stop time / the parent's probe time
    proven: dict[str, list] = {k: [] for k in ("lo", "hi", "t_entry", "width", "target", "family", "depth")}
    stats = {"integrated": 0, "proven": 0, "skipped_by_probe": 0, "rounds": 0,
             "reasons": {r: 0 for r in REASONS[1:]}, "proven_at_t0_in_chain": 0, "box_steps": 0,
             "entered_tiling": 0}
    history = []   # per round: boxes integrated so far, proven boxes kept so far (boxes are stored in round order)
    from tqdm.auto import tqdm

    bar = tqdm(total=0, desc="flow", unit="box", disable=not (progress and sys.stderr.isatty()))
    try:
        while pending.m:
            budget = settings.max_boxes - stats["integrated"]
            todo = np.flatnonzero(reach)
            if budget <= 0:
                break
            if todo.size > budget:  # the budget ends in this round: the most promising cells first
                group = np.column_stack([pending.family[todo], pending.split[todo]])
                todo = np.sort(todo[budget_order(tprobe[todo], promise[todo], settings.budget_order, group)[:budget]])
            stats["skipped_by_probe"] += int(np.sum(~reach))
            tset = list(core)
            chain_id = tiling_id = -1
            fat = [f != cl.SLICE for f in proven["family"]] if n > 2 else [np.ones(f.size, bool) for f in
                                                                         proven["family"]]
            if settings.chain and proven["lo"] and sum(int(np.sum(f)) for f in fat):
                # slice boxes of an n > 2 system are thin off the plane: no enclosure fits in one, skip them
                chain_id = len(tset)
                sel = [np.asarray(f, bool) for f in fat]
                tset.append(BoxTarget(np.vstack([a[k] for a, k in zip(proven["lo"], sel, strict=True)]),
                                      np.vstack([a[k] for a, k in zip(proven["hi"], sel, strict=True)]),
                                      name="chain"))
                tiling = window_tiling(np.vstack(proven["lo"]), np.vstack(proven["hi"]),
                                       np.concatenate(proven["family"]), settings)
                if tiling is not None and settings.tiling:  # the window tree's proven cells as one set
                    tiling_id = len(tset)
                    tset.append(tiling)
            batch = pending.take(todo)
            bar.total += batch.m
            bar.refresh()
            res = _run_round(step, TargetSet(tset), batch, settings, executor, bar)
            stats["integrated"] += batch.m
            stats["box_steps"] += int(res["steps"].sum())
            stats["rounds"] += 1
            for k, r in enumerate(REASONS[1:], start=1):
                stats["reasons"][r] += int(np.sum(res["reason"] == k))
            ok = res["reason"] == 1
            redundant = ok & (res["t"] == 0) & (res["target"] >= chain_id) & (chain_id >= 0)  # in earlier boxes
            stats["proven_at_t0_in_chain"] += int(redundant.sum())
            stats["entered_tiling"] += int(np.sum(ok & ~redundant & (res["target"] == tiling_id) & (tiling_id >= 0)))
            keep = ok & ~redundant
            for key, arr in (("lo", batch.lo), ("hi", batch.hi), ("t_entry", res["t"]), ("width", res["width"]),
                             ("target", res["target"]), ("family", batch.family), ("depth", batch.depth)):
                proven[key].append(arr[keep])
            stats["proven"] += int(ok.sum())
            history.append({"round": stats["rounds"] - 1, "integrated": stats["integrated"],
                            "boxes": int(sum(a.shape[0] for a in proven["lo"]))})
            if todo.size < int(reach.sum()):
                break  # budget spent
            failed = np.ones(pending.m, bool)
            failed[todo[ok]] = False
            stretch = pending.hi - pending.lo                      # cells not integrated: their own edges
            share = np.zeros(pending.m)                           # how far each integrated cell's flow got
            if todo.size:
                stretch[todo] = res["stretch"]
                share[todo] = res["t"] / np.maximum(tprobe[todo], 1e-12)
            kids, owner = _split(pending, failed, stretch, max_depth, settings.split_rule)
            ktime = probe(kids)
            kreach = np.isfinite(ktime)
            # a parent none of whose children's centres reaches K is not split (its children are dropped)
            alive = np.bincount(owner, weights=kreach, minlength=pending.m) > 0
            keep_kids = alive[owner]
            promise = share[owner][keep_kids]
            pending, reach, tprobe = kids.take(np.flatnonzero(keep_kids)), kreach[keep_kids], ktime[keep_kids]
    finally:
        bar.close()
    boxes = {k: (np.concatenate(v) if v else np.zeros((0, n) if k in ("lo", "hi") else 0))
             for k, v in proven.items()}
    names = [t.name for t in core] + ["chain"]
    boxes["target"] = np.where(boxes["target"] >= len(core), len(core), boxes["target"]).astype(np.int64)
    evidence = {"method": "flow: validated Taylor/Lohner integration into K", "targets": names,
                "K": {"name": K.name, "type": K.type_name, "evidence_keys": sorted(K.evidence)},
                "settings": settings.to_dict(), "window": w,
                "slices": [list(p) for p in _slices(system, slices)],
                "points": 0 if points is None else int(np.asarray(points).shape[0]), "box": bool(box),
                "stats": stats, "history": history, "families": list(cl.FAMILIES),
                "step": type(step).__name__, "tape_backend": getattr(step.tapes, "backend", None)}
    bare = FlowCertified(K, boxes, name=name, evidence=evidence)
    rec = flow_record(system, bare, K, settings, step, len(core), stats)
    return FlowCertified(K, boxes, name, "verified", "verified", evidence, rec)
