"""Every figure type rendered from a stored run (`figures_from_run`): legend entries, axis labels with the case's
state names and units, the unproven certificate named, the proposed region's core named, smoke watermark."""

import matplotlib
import pytest
from matplotlib.figure import Figure
from stored_run import disc_oracle, make_run

from certroa.pipeline.figures import figures_from_run


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for case in ("case1", "case2"):
        d = tmp_path_factory.mktemp(case)
        make_run(case, d)
        out[case] = d
    return out


@pytest.fixture(scope="module")
def figs(runs):
    return {case: figures_from_run(d, oracle=disc_oracle(2 if case == "case1" else 4)) for case, d in runs.items()}


def texts(fig: Figure) -> list[str]:
    out = [t.get_text() for t in fig.texts]
    for ax in fig.axes:
        out += [ax.get_xlabel(), ax.get_ylabel(), ax.get_title()]
        if ax.get_legend() is not None:
            out += [t.get_text() for t in ax.get_legend().get_texts()]
    for leg in fig.legends:
        out += [t.get_text() for t in leg.get_texts()]
    return out


def legend(fig: Figure) -> list[str]:
    leg = fig.legends[0] if fig.legends else next(ax.get_legend() for ax in fig.axes if ax.get_legend())
    return [t.get_text() for t in leg.get_texts()]


def test_every_figure_type_is_drawn(figs):
    assert set(figs["case1"]) == {"roa_comparison", "gp_std", "gp_section", "coverage_vs_queries", "case_bars"}
    assert set(figs["case2"]) == set(figs["case1"]) | {"slices"}
    assert all(isinstance(f, Figure) for c in figs.values() for f in c.values())


@pytest.mark.parametrize("name", ["roa_comparison", "slices", "gp_std"])
def test_slice_figures_name_states_units_and_every_method(figs, name):
    case = "case2" if name == "slices" else "case1"
    fig = figs[case][name]
    labels = [ax.get_xlabel() for ax in fig.axes] + [ax.get_ylabel() for ax in fig.axes]
    if case == "case1":
        assert "x1 = Δδ (rad)" in labels and "x2 = ω (rad/s)" in labels
    else:
        assert {"x1 = Δδ1 (rad)", "x4 = ν2 (rad/s)"} <= set(labels)
    assert not any("dd1" in t or "nu1" in t for t in labels)
    entries = legend(fig)
    assert any(e.startswith("proposed") and "grown from the LQR" in e for e in entries)
    if name != "gp_std":  # gp_std draws only the proposed region over the GP's std
        assert "true ROA (oracle)" in entries
        assert any(e.startswith("LQR") for e in entries)
        assert any("neural" in e and "NOT PROVEN (inconclusive)" in e for e in entries)
    else:
        assert any(e.startswith("oracle queries (20)") for e in entries)


def test_regions_are_filled_not_only_outlined(figs):
    ax = figs["case1"]["roa_comparison"].axes[0]
    filled = [c for c in ax.collections if isinstance(c, matplotlib.contour.ContourSet) and c.filled]
    assert len(filled) >= 3  # lqr, neural (hatched), proposed
    assert any(any(h for h in (c.hatches or []) if h) for c in filled)  # the unproven one is hatched


def test_summary_figures(figs):
    bars, curve, section = (figs["case1"][k] for k in ("case_bars", "coverage_vs_queries", "gp_section"))
    entries = legend(bars)
    assert "paper: Lipschitz" in entries and "true ROA (oracle)" in entries
    assert "not proven" in [t.get_text() for t in bars.axes[0].texts]  # no zero bar for the unproven neural
    assert "%" in bars.axes[0].get_ylabel()
    assert curve.axes[0].get_xlabel() == "oracle queries (simulations)"
    assert any("NOT PROVEN" in e for e in legend(curve)) and "paper (proposed)" in legend(curve)
    assert any(e.startswith("LCB mu − 1 sigma") for e in legend(section))  # the readout's own beta
    assert "state units" in section.axes[0].get_xlabel()


def test_smoke_runs_are_watermarked(figs):
    for fig in figs["case1"].values():
        assert any("SMOKE RUN" in t for t in texts(fig))


def test_a_case_without_paper_values_has_no_paper_bars(tmp_path):
    import shutil

    import certroa
    from certroa.systems import case_file

    src = case_file.resolve("case1").read_text()
    mine = tmp_path / "mine.toml"
    mine.write_text(src[:src.index("[paper]")].replace('name = "case1"', 'name = "mine"'))
    d = tmp_path / "run"
    make_run(str(mine), d, smoke=False)
    fig = figures_from_run(d, system=certroa.load_case(mine), oracle=disc_oracle(2))["case_bars"]
    assert not any("paper" in e for e in legend(fig)) and not any("SMOKE" in t for t in texts(fig))
    assert "(2.23)" not in (d / "tables.md").read_text()
    shutil.rmtree(d)


def test_a_user_case_file_is_found_again_from_the_run_even_when_deleted(tmp_path):
    """results.json records the case file (path, sha256, text): the figures of a run on a user's own case come
    back without naming the case again, also after the file is gone (before: CaseError "unknown case")."""
    from certroa.systems import case_file

    src = case_file.resolve("case1").read_text()
    mine = tmp_path / "mine.toml"
    mine.write_text(src[:src.index("[paper]")].replace('name = "case1"', 'name = "mine"'))
    d = tmp_path / "run"
    make_run(str(mine), d)
    mine.unlink()
    figs = figures_from_run(d, oracle=disc_oracle(2))
    assert {"roa_comparison", "case_bars"} <= set(figs)
    assert any("mine" in t for ax in figs["case_bars"].axes for t in [x.get_text() for x in ax.get_xticklabels()])
