"""Every figure renders from synthetic regions and arrays, to a non-trivial PNG, into a user's axes, and without
touching matplotlib's global state (pyplot, backend, rcParams)."""

import numpy as np
import pytest

from certroa.evaluation import Slice, TruthMap
from certroa.evaluation.plots import (
    boundary_point,
    plot_case_bars,
    plot_coverage_curve,
    plot_gp_section,
    plot_gp_std,
    plot_roa_comparison,
    plot_slice_grid,
    plot_truth_map,
)
from certroa.evaluation.plots._style import axis_labels
from certroa.regions import Ball, QuadraticSublevel, Union


def disc_truth(sl, r, k=81):
    axis = np.linspace(-sl.window, sl.window, k)
    return TruthMap(sl, axis, (np.linalg.norm(sl.grid(axis), axis=1) < r).reshape(k, k).astype(np.int8))


def assert_png(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def regions(n):
    P = np.eye(n)
    P[0, 1] = P[1, 0] = 0.3
    return {"lqr": Ball(0.2, n), "neural": QuadraticSublevel(P, 0.15),
            "proposed": Union([Ball(0.3, n), Ball(0.35, n, center=np.r_[0.2, 0.1, np.zeros(n - 2)])])}


def test_roa_comparison_with_trajectories(tmp_path):
    sl = Slice((0, 1), 2, 1.0)
    t = np.linspace(0, 10, 200)
    traj_in = np.column_stack([0.5 * np.exp(-0.3 * t) * np.cos(t), -0.5 * np.exp(-0.3 * t) * np.sin(t)])
    traj_out = np.column_stack([0.6 + 0.3 * t, 0.3 * np.ones_like(t)])
    plot_roa_comparison(regions(2), sl, tmp_path / "roa.png", truth=disc_truth(sl, 0.7),
                        trajectories={"inside": (t, traj_in, 1), "outside": (t, traj_out, 0)})
    assert_png(tmp_path / "roa.png")


def test_boundary_point_of_a_ball():
    sl = Slice((0, 2), 3, 1.0)
    assert boundary_point(Ball(0.45, 3), sl, [1.0, 1.0]) == pytest.approx(0.45, abs=1e-6)
    assert boundary_point(Ball(0.45, 3, center=[0.6, 0, 0]), sl, [1.0, 0.0]) == 0.0


def test_gp_figures(tmp_path):
    sl = Slice((0, 1), 2, 1.0)
    axis = np.linspace(-1, 1, 60)
    A, B = np.meshgrid(axis, axis, indexing="ij")
    sigma = 0.3 * (1 - np.exp(-(A**2 + B**2) / 0.2))
    q = np.random.default_rng(0).uniform(-0.6, 0.6, (30, 2))
    plot_gp_std(axis, sigma, sl, tmp_path / "std.png", queries=q, regions={"proposed": Ball(0.5, 2)})
    assert_png(tmp_path / "std.png")
    s = np.linspace(-1, 1, 300)
    mu = 1 / (1 + np.exp(20 * (np.abs(s) - 0.6)))
    sd = 0.05 + 0.2 * np.exp(-((np.abs(s) - 0.6) ** 2) / 0.01)
    plot_gp_section(s, mu, sd, tmp_path / "gp.png", oracle_labels=(np.abs(s) < 0.65).astype(int))
    assert_png(tmp_path / "gp.png")


def test_slice_grid_and_summaries(tmp_path):
    slices = [Slice(p, 4, 0.8) for p in ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))]
    truths = {sl.name: disc_truth(sl, 0.6) for sl in slices}
    plot_slice_grid(regions(4), slices, tmp_path / "grid.png", truths=truths)
    plot_coverage_curve({"proposed": ([0, 20, 40], [10.0, 25.0, 31.0])}, tmp_path / "cov.png",
                        references={"lqr": 2.0, "neural": 12.0}, truth_pct=60.0, paper=(50, 44.63))
    plot_case_bars({"case1": {"lqr": 3.0, "proposed": 50.0}, "case2": {"lqr": 4.0, "proposed": 30.0}},
                   tmp_path / "bars.png", paper={"case1": {"lqr": 2.23, "proposed": 44.63}},
                   truth={"case1": 60.0, "case2": 45.0})
    for f in ("grid", "cov", "bars"):
        assert_png(tmp_path / f"{f}.png")


def test_truth_map(tmp_path):
    from types import SimpleNamespace

    sl = Slice((0, 1), 2, 1.0)
    tm = disc_truth(sl, 0.6)
    fig = plot_truth_map(SimpleNamespace(labels=tm.labels, axis=tm.axis, pair=(0, 1)), tmp_path / "t.png",
                         state_labels=["x1 = a (rad)", "x2 = b (rad/s)"])
    assert_png(tmp_path / "t.png")
    assert fig.axes[0].get_xlabel() == "x1 = a (rad)"
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["stable (oracle)", "unstable"]


def test_plots_draw_into_a_users_axes_and_leave_global_state_alone():
    """A user composes a figure of their own; certroa changes no rcParams, backend or pyplot registry."""
    import sys

    import matplotlib
    from matplotlib.figure import Figure

    before, backend = dict(matplotlib.rcParams), matplotlib.get_backend()
    fig = Figure(figsize=(8, 4))
    a, b = fig.subplots(1, 2)
    sl = Slice((0, 1), 2, 1.0)
    assert plot_roa_comparison(regions(2), sl, ax=a, truth=disc_truth(sl, 0.7), k=41) is fig
    assert plot_coverage_curve({"proposed": ([0, 10], [5.0, 9.0])}, ax=b) is fig
    assert a.get_legend() is not None and b.get_legend() is not None and len(fig.axes) == 2
    assert dict(matplotlib.rcParams) == before and matplotlib.get_backend() == backend
    if "matplotlib.pyplot" in sys.modules:  # another test may have imported it: then it holds no figure of ours
        assert not sys.modules["matplotlib.pyplot"].get_fignums()


def test_axis_labels():
    assert axis_labels(["Δδ1", "ν1"], ["rad", "rad/s"]) == ["x1 = Δδ1 (rad)", "x2 = ν1 (rad/s)"]
    assert axis_labels(["x1", "x2"]) == ["x1", "x2"]
