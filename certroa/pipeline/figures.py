"""The figures of a run (`DIR/figures/*.png`), drawn from the method regions, truth maps and the oracle.

* `roa_comparison.png` (paper Fig. roa_9bus): first slice, every method filled, the true ROA dashed, a
  trajectory started just inside and one just outside the proposed boundary (the direction is the one, of 48 in
  the slice, where the oracle confirms inside stable / outside unstable with the boundary farthest out).
* `slices.png` (Cases II/III figures): all slices, every method over the true ROA.
* `gp_std.png` (Fig. framework), `gp_section.png` (Fig. gp): from the expansion's GP posterior.
* `coverage_vs_queries.png`: the expansion history; `case_bars.png` (Fig. topo_4mg): this case (and the paper's
  numbers when the case file has a `[paper]` table).

Axes carry the case's state names and units; the proposed region's legend names the verified core it grew from;
a certificate the verifier did not prove is hatched and named "NOT PROVEN"; smoke runs are watermarked.
`figures_from_run(DIR)` draws the same figures again from a finished run (returns `{name: Figure}`).
The trajectory states and line labels are evaluation-only oracle calls, not counted as any method's queries.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from certroa.evaluation import Slice, TruthMap
from certroa.evaluation.plots import (
    LABELS,
    axis_labels,
    boundary_points,
    plot_case_bars,
    plot_coverage_curve,
    plot_gp_section,
    plot_gp_std,
    plot_roa_comparison,
    plot_slice_grid,
    save,
    watermark,
)
from certroa.evaluation.slices import slices_of
from certroa.pipeline.report import paper_of

QUERIES_FILE = "expansion/queries.npy"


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
    # 8 halvings of the march's bracket (window corner / 199) place each boundary to 2e-5 of the corner radius,
    # far inside the +-4 % margin of the start states; the default 40 cost a costly rule (the LCB readout,
    # whose segments at its own boundary bisect to full depth) 100+ CPU s on a 2-D case, for no visible change
    radii = boundary_points(region, sl, D, iters=8)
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


def method_labels(doc: dict) -> dict:
    """Legend text per method; the proposed region names the verified core it grew from."""
    labels = {}
    core = ((doc["methods"].get("proposed") or {}).get("summary") or {}).get("core")
    if core:
        labels["proposed"] = f"{LABELS['proposed']}, grown from the {LABELS.get(core, core)} core"
    return labels


def state_labels(doc: dict) -> list[str]:
    """Axis texts with units (`results.json` `state_names`, `state_units`)."""
    return axis_labels(doc["state_names"], doc.get("state_units"))


def build_figures(system, doc: dict, regions: dict, maps: dict, oracle, *, posterior=None, queries=None,
                  figure_grid: int = 161) -> dict:
    """Every figure the run's outputs allow, as `{file stem: Figure}` (nothing saved)."""
    slices = slices_of(system)
    names, k, labels, figs = state_labels(doc), figure_grid, method_labels(doc), {}
    sl = slices[0]
    focus = regions.get("proposed") or next(iter(regions.values()), None)
    direction = None
    if focus is not None:
        picked = pick_trajectories(system, focus, sl, oracle)
        traj = None
        if picked is not None:
            traj, direction = picked
        figs["roa_comparison"] = plot_roa_comparison(regions, sl, truth=maps.get(sl.name), trajectories=traj, k=k,
                                                     state_labels=names, labels=labels)
    if len(slices) > 1 and regions:
        figs["slices"] = plot_slice_grid(regions, slices, truths=maps, k=min(k, 121), state_labels=names,
                                         labels=labels, title=f"{system.name}: ROA estimates on every slice")
    prop = doc["methods"].get("proposed") or {}
    if posterior is not None:
        axis = sl.axis(k)
        _, sd = posterior.mean_std(sl.grid(axis))
        figs["gp_std"] = plot_gp_std(axis, sd.reshape(k, k), sl, queries=queries,
                                     regions={"proposed": regions["proposed"]} if "proposed" in regions else None,
                                     k=k, state_labels=names, labels=labels)
        d = np.zeros(system.n)
        if direction is None:
            d[sl.pair[0]] = 1.0
        else:
            d[sl.pair[0]], d[sl.pair[1]] = direction
        s = np.linspace(-np.sqrt(2) * sl.window, np.sqrt(2) * sl.window, 201)
        X = s[:, None] * d[None, :]
        mu, sd = posterior.mean_std(X)
        st = doc["settings"]["methods"].get("proposed") or {}
        readout = regions.get("proposed")
        where = "the trajectory ray" if direction is not None else f"the {names[sl.pair[0]].split(' (')[0]} axis"
        figs["gp_section"] = plot_gp_section(s, mu, sd, beta=getattr(readout, "beta", st.get("beta", 3.0)),
                                             gamma=getattr(readout, "gamma", st.get("gamma", 0.9)),
                                             oracle_labels=oracle.label(X).labels,
                                             xlabel=f"s: the state x = s d on {where} through the SEP "
                                                    "(||d|| = 1, state units)")
    rows = [h for h in (prop.get("history") or []) if h.get("mean_pct") is not None]
    paper = paper_of(doc)
    statuses = {m: e["status"] for m, e in doc["methods"].items()}
    if rows:
        refs = {m: doc["methods"][m]["mean_pct"] for m in regions if m != "proposed"}
        pq = paper.value("proposed")
        figs["coverage_vs_queries"] = plot_coverage_curve(
            {"proposed": ([h["queries"] for h in rows], [h["mean_pct"] for h in rows])}, references=refs,
            truth_pct=(doc["truth"] or {}).get("mean_pct"), labels=labels, statuses=statuses,
            paper=None if pq is None or paper.queries is None else (paper.queries, pq))
    values = {doc["case"]: {m: e["mean_pct"] for m, e in doc["methods"].items() if e["mean_pct"] is not None}}
    if values[doc["case"]] or any(s in ("failed", "skipped") for s in statuses.values()):
        pub = {doc["case"]: {m: paper.value(m) for m in paper.methods}} if paper.present else None
        figs["case_bars"] = plot_case_bars(values, paper=pub, statuses={doc["case"]: statuses}, labels=labels,
                                           paper_labels={m: paper.column(m) for m in paper.methods},
                                           truth={doc["case"]: doc["truth"]["mean_pct"]} if doc.get("truth") else None)
    if doc.get("smoke"):
        for fig in figs.values():
            watermark(fig)
    return figs


def draw_figures(system, doc: dict, outputs: dict, maps: dict, oracle, fig_dir, config, regions: dict | None = None
                 ) -> list:
    """Draw and save every figure of a run into `fig_dir`; returns the paths written.  `regions`: the region to
    draw per method (default each output's region; the run passes its `CachedRegion`s, whose masks on the figure
    rasters the comparison and GP figures then share)."""
    fig_dir = Path(fig_dir)
    prop = outputs.get("proposed")
    art = prop.artifacts if prop is not None else {}
    regions = {name: (regions or {}).get(name, o.region) for name, o in outputs.items()}
    figs = build_figures(system, doc, regions, maps, oracle,
                         posterior=art.get("posterior"), queries=art.get("queries"),
                         figure_grid=config.run.figure_grid)
    return [save(fig, fig_dir / f"{name}.png") for name, fig in figs.items()]


def _system_of(doc: dict):
    """The run's System: the case file results.json records (path + sha256, else its stored text), so a user's
    own case file is found again; a record without it (older runs) falls back to the case name."""
    from certroa.systems import load_case, load_recorded

    if isinstance((doc.get("system") or {}).get("case"), dict):
        return load_recorded(doc["system"])
    return load_case(doc["case"])


def figures_from_run(run_dir, system=None, oracle=None, figure_grid: int | None = None) -> dict:
    """The figures of a finished run, drawn again from its files: `{file stem: Figure}`.

    Args:
        run_dir: the directory `certroa run` wrote (results.json, regions/, truth/, expansion/).
        system: the System of the run (default: the case file results.json records, `load_recorded`; a
            user's own case file included).
        oracle: the oracle for the trajectories and the labels along the GP section (default: the case's
            `SimulationOracle`); evaluation-only calls.
        figure_grid: raster points per axis (default: the run's).
    """
    from certroa.oracle import SimulationOracle
    from certroa.pipeline import results
    from certroa.regions import load_region

    run_dir = Path(run_dir)
    doc = results.read(run_dir)
    system = system or _system_of(doc)
    oracle = oracle or SimulationOracle(system)
    regions = {m: load_region(run_dir / e["region"]) for m, e in doc["methods"].items() if e.get("region")}
    maps = {}
    for f in sorted((run_dir / "truth").glob("slice_*.npz")):
        with np.load(f) as z:
            sl = Slice(tuple(int(v) for v in z["pair"]), system.n, float(doc["settings"]["evaluation"]["window"]))
            maps[sl.name] = TruthMap(sl, z["axis"], z["labels"])
    qfile = run_dir / QUERIES_FILE
    return build_figures(system, doc, regions, maps, oracle, posterior=getattr(regions.get("proposed"), "posterior",
                                                                                   None),
                         queries=np.load(qfile) if qfile.exists() else None,
                         figure_grid=figure_grid or doc["settings"]["pipeline"].get("figure_grid", 161))


def write_queries(outputs: dict, out_dir) -> Path | None:
    """Save the expansion's oracle query states (`expansion/queries.npy`, `(q, n)`) for `figures_from_run`."""
    q = (outputs.get("proposed").artifacts.get("queries") if outputs.get("proposed") else None)
    if q is None:
        return None
    path = Path(out_dir) / QUERIES_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    np.save(path, np.asarray(q, float))
    return path


__all__ = ["build_figures", "draw_figures", "figures_from_run", "write_queries", "method_labels", "state_labels",
           "pick_trajectories", "simulate"]
