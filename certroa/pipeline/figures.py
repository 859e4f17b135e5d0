"""The figures of a run (`DIR/figures/*.png`), drawn from the method outputs, truth maps and the oracle.

* `roa_comparison.png` (paper Fig. roa_9bus): first slice, every method, a trajectory started just inside
  and one just outside the proposed boundary (the direction is the one, of 24 in the slice, where the
  oracle confirms inside stable / outside unstable with the boundary farthest out).
* `slices.png` (Cases II/III figures): all slices, every method over the true ROA.
* `gp_std.png` (Fig. framework), `gp_section.png` (Fig. gp): from the expansion's GP posterior.
* `coverage_vs_queries.png`: the expansion history; `case_bars.png` (Fig. topo_4mg): this case vs the paper.

The trajectory states and line labels are evaluation-only oracle calls, not counted as any method's queries.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from certroa.evaluation.paper import PAPER_COLUMN_OF_METHOD, paper_value
from certroa.evaluation.plots import (
    boundary_point,
    plot_case_bars,
    plot_coverage_curve,
    plot_gp_section,
    plot_gp_std,
    plot_roa_comparison,
    plot_slice_grid,
)
from certroa.evaluation.slices import slices_of


def simulate(system, x0: np.ndarray, t_end: float, points: int = 1500):
    """Dense trajectory for display (scipy DOP853); `(t (T,), X (T, n))`, stopped beyond ||x|| = 10."""
    def leave(t, x):
        return np.linalg.norm(x) - 10.0

    leave.terminal = True
    sol = solve_ivp(lambda t, x: system.f(x[None, :])[0], (0.0, t_end), x0, method="DOP853", rtol=1e-8,
                    atol=1e-10, t_eval=np.linspace(0, t_end, points), events=leave)
    return sol.t, sol.y.T


def pick_trajectories(system, region, sl, oracle, t_end: float = 30.0, directions: int = 48, margin: float = 0.04):
    """Start states just inside / just outside `region` along the best ray of slice `sl`, with oracle labels.

    Rays whose boundary point lies on the window's edge are skipped (there the region is cut by the window, not
    by its own boundary).  Among the rest, the ray with the farthest boundary where the oracle says inside
    stable and outside unstable is taken; if there is none, the farthest boundary (the figure then shows that
    the estimate is conservative there).  Returns `({"inside": (t, X, label), "outside": ...}, direction)`.
    """
    angles = np.linspace(0, 2 * np.pi, directions, endpoint=False)
    D = np.column_stack([np.cos(angles), np.sin(angles)])
    radii = np.array([boundary_point(region, sl, d) for d in D])
    edge = np.max(np.abs(D * radii[:, None]), axis=1) >= (1 - margin) * sl.window / (1 + margin)
    ok = (radii > 0) & ~edge
    if not ok.any():
        ok = radii > 0
    if not ok.any():
        return None
    idx = np.flatnonzero(ok)
    U_in, U_out = D[idx] * (radii[idx] * (1 - margin))[:, None], D[idx] * (radii[idx] * (1 + margin))[:, None]
    labels = oracle.label(np.vstack([sl.embed(U_in), sl.embed(U_out)])).labels
    lab_in, lab_out = labels[:idx.size], labels[idx.size:]
    good = (lab_in == 1) & (lab_out == 0)
    j = int(np.argmax(np.where(good, radii[idx], -1.0))) if good.any() else int(np.argmax(radii[idx]))
    out = {}
    for key, U, lab in (("inside", U_in, lab_in), ("outside", U_out, lab_out)):
        t, X = simulate(system, sl.embed(U[j][None, :])[0], t_end)
        out[key] = (t, X, int(lab[j]))
    return out, D[idx[j]]


def draw_figures(system, doc: dict, outputs: dict, maps: dict, oracle, fig_dir, config) -> list:
    """Draw every figure that the run's outputs allow; returns the paths written."""
    fig_dir.mkdir(parents=True, exist_ok=True)
    slices = slices_of(system)
    regions = {name: o.region for name, o in outputs.items()}
    names, k, paths = list(system.state_names), config.run.figure_grid, []
    sl = slices[0]
    focus = regions.get("proposed") or next(iter(regions.values()), None)
    direction = None
    if focus is not None:
        picked = pick_trajectories(system, focus, sl, oracle)
        traj = None
        if picked is not None:
            traj, direction = picked
        paths.append(plot_roa_comparison(regions, sl, fig_dir / "roa_comparison.png", truth=maps.get(sl.name),
                                         trajectories=traj, k=k, state_names=names))
    if len(slices) > 1 and regions:
        paths.append(plot_slice_grid(regions, slices, fig_dir / "slices.png", truths=maps, k=min(k, 121),
                                     state_names=names, title=f"{system.name}: ROA estimates on every slice"))
    prop = outputs.get("proposed")
    post = prop.artifacts.get("posterior") if prop is not None else None
    if post is not None:
        axis = sl.axis(k)
        mu, sd = post.mean_std(sl.grid(axis))
        paths.append(plot_gp_std(axis, sd.reshape(k, k), sl, fig_dir / "gp_std.png",
                                 queries=prop.artifacts.get("queries"), regions={"proposed": prop.region}, k=k,
                                 state_names=names))
        d = np.zeros(system.n)
        if direction is None:
            d[sl.pair[0]] = 1.0
        else:
            d[sl.pair[0]], d[sl.pair[1]] = direction
        s = np.linspace(-np.sqrt(2) * sl.window, np.sqrt(2) * sl.window, 201)
        X = s[:, None] * d[None, :]
        mu, sd = post.mean_std(X)
        lab = oracle.label(X).labels
        st = config.settings.expansion
        paths.append(plot_gp_section(s, mu, sd, fig_dir / "gp_section.png", beta=st.beta, gamma=st.gamma, labels=lab,
                                     xlabel="s along the line x = s d through the SEP (the trajectory ray)"))
    rows = [h for h in (prop.history or []) if h.get("mean_pct") is not None] if prop is not None else []
    if rows:
        q = [h["queries"] for h in rows]
        v = [h["mean_pct"] for h in rows]
        refs = {m: doc["methods"][m]["mean_pct"] for m in regions if m != "proposed"}
        pq = paper_value(doc["case"], "proposed")
        from certroa.evaluation.paper import PAPER_QUERIES

        paths.append(plot_coverage_curve({"proposed": (q, v)}, fig_dir / "coverage_vs_queries.png", references=refs,
                                         truth_pct=(doc["truth"] or {}).get("mean_pct"),
                                         paper=None if pq is None else (PAPER_QUERIES[doc["case"]], pq)))
    values = {doc["case"]: {m: e["mean_pct"] for m, e in doc["methods"].items() if e["mean_pct"] is not None}}
    paper = {doc["case"]: {m: paper_value(doc["case"], m) for m in PAPER_COLUMN_OF_METHOD}}
    truth = {doc["case"]: doc["truth"]["mean_pct"]} if doc.get("truth") else None
    if values[doc["case"]]:
        paths.append(plot_case_bars(values, fig_dir / "case_bars.png", paper=paper, truth=truth))
    return paths
