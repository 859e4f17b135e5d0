"""`certroa recheck` of a `flow` record: the core's proof re-run, then every box re-integrated (a sound re-proof).

Boxes are re-proven round by round in order of `depth` (the round each was proven in): a box of depth d is
integrated with the recorded settings and step into the core's entry tests and the boxes of depth < d (already
re-proven here; their window-tree cells also as one tiling, `tiling.py`, as `certify_flow` does), so chaining
cannot become circular.  Every box must enter a target again: the integration is
deterministic, so a box that no longer enters means another machine's round-off or a changed file (status
inconclusive, naming the box).  The cost is at most the certify run's (only the proven boxes are integrated);
above `MAX_BOXES` boxes only the record's structure and children are checked, and the outcome says so
(inconclusive).
"""

from __future__ import annotations

import numpy as np

from certroa.certificates.recheck import register_recheck, run

#: largest number of boxes re-integrated by a recheck (at the 100-600 boxes per CPU second measured here,
#: benchmarks/results/flow.md, about 5-30 CPU minutes)
MAX_BOXES = 200_000


def _flow(record, region, system, ctx):
    from certroa.certificates.flow.integrate import integrate
    from certroa.certificates.flow.step2 import make_step
    from certroa.certificates.flow.targets import BoxTarget, TargetSet, targets_of
    from certroa.certificates.flow.tiling import window_tiling
    from certroa.settings.flow import FlowSettings

    st, why = run(record.children[0], region.core, system, ctx)
    if st != "verified":
        return st, f"the core K: {why}"
    claim = record.claim
    b = region.boxes
    m = int(b["lo"].shape[0])
    if m > MAX_BOXES:
        return "inconclusive", (f"core re-proven and record structure checked; the {m} boxes were NOT re-integrated "
                                f"(more than {MAX_BOXES}, certroa.certificates.flow.recheck.MAX_BOXES)")
    settings = FlowSettings(**claim["settings"])
    step = make_step(system, settings)
    if type(step).__name__ != claim["step"]:
        return "inconclusive", f"the recorded step {claim['step']} is not the one these settings make here"
    core = targets_of(region.core, system)
    steps = 0
    for d in np.unique(b["depth"]):
        sel = np.flatnonzero(b["depth"] == d)
        earlier = b["depth"] < d
        tset = list(core) + ([BoxTarget(b["lo"][earlier], b["hi"][earlier], name="chain")] if earlier.any() else [])
        tiling = window_tiling(b["lo"][earlier], b["hi"][earlier], b["family"][earlier], settings) \
            if earlier.any() else None
        if tiling is not None and settings.tiling:  # as certify_flow: the window tree's proven cells as one set
            tset.append(tiling)
        for a in range(0, sel.size, settings.chunk):
            idx = sel[a:a + settings.chunk]
            out = integrate(step, TargetSet(tset), b["lo"][idx], b["hi"][idx], settings)
            steps += int(out.steps.sum())
            if not out.proven.all():
                k = int(idx[np.flatnonzero(~out.proven)[0]])
                return "inconclusive", f"box {k} (depth {int(d)}) was not re-proven: its enclosure entered no target"
    return "verified", f"core re-proven; all {m} boxes re-integrated into their targets ({steps} validated steps)"


register_recheck("flow", _flow)
