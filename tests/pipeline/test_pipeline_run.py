"""The pipeline end to end with stand-in methods and a stand-in oracle (fast, and independent of the stages'
numbers): schema, determinism, region round trips, truth comparison, failure handling, tables, figures."""

import json

import numpy as np
import pytest

import certroa
from certroa.errors import VerificationError
from certroa.oracle import FunctionOracle, OracleSettings
from certroa.pipeline import MethodOutput, PipelineConfig, results, run_pipeline
from certroa.regions import Ball, QuadraticSublevel, Union

TRUE_R = 0.7  # the stand-in oracle: stable iff ||x|| < 0.7


def disc_label(x):
    return int(np.linalg.norm(x) < TRUE_R)


def oracle():
    return FunctionOracle(disc_label, 2, OracleSettings(t_max=10.0), chunk_size=100_000)


def fake_impls(seed_dependent=True):
    def lqr(system, config, context):
        return MethodOutput(QuadraticSublevel(np.diag([1.0, 2.0]), 0.1, name="lqr"), summary={"level": 0.1})

    def neural(system, config, context):
        # deliberately too big for the stand-in truth: its false inclusion must show
        return MethodOutput(QuadraticSublevel(np.eye(2), 0.81, name="neural"))

    def quadratic(system, config, context):
        raise VerificationError("not built in this test")

    def sos(system, config, context):
        return MethodOutput(QuadraticSublevel(np.diag([1.0, 1.5]), 0.2, name="sos"), summary={"level": 0.2})

    def flow(system, config, context):  # a stand-in (not a proven region: the readout statement is skipped)
        return MethodOutput(Ball(0.3, 2, name="flow"), summary={"boxes": 0})

    def proposed(system, config, context):
        rng = np.random.default_rng(config.run.seed)
        c = rng.uniform(-0.1, 0.1, 2) if seed_dependent else np.zeros(2)
        region = Union([context["regions"]["lqr"], Ball(0.5, 2, center=c)], name="proposed")
        hist = [{"queries": q, "mean_pct": 10.0 + q / 10} for q in (0, 10, 20)]
        return MethodOutput(region, queries=20, history=hist, settings=config.settings.expansion.to_dict())

    return {"lqr": lqr, "quadratic": quadratic, "sos": sos, "neural": neural, "flow": flow, "proposed": proposed}


def cfg(**kw):
    base = dict(samples=4000, grid=20, box_samples=2000, truth=True, truth_grid=31, truth_box=500, figure_grid=41,
                progress=False, budget=20)
    base.update(kw)
    return PipelineConfig.build(certroa.load_case("case1"), **base)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    run_pipeline("case1", d, cfg(), impls=fake_impls(), oracle=oracle())
    return d


def test_results_follow_the_schema(run_dir):
    doc = results.read(run_dir)
    assert doc["case"] == "case1" and doc["n"] == 2
    assert list(doc["methods"]) == ["lqr", "quadratic", "neural", "flow", "proposed"]  # DEFAULT_METHODS (sos opt-in)
    assert doc["methods"]["quadratic"]["status"] == "failed"
    assert "not built" in doc["methods"]["quadratic"]["error"]
    assert doc["methods"]["proposed"]["queries"] == 20
    assert doc["settings"]["methods"]["proposed"]["budget"] == 20 and doc["settings"]["samples"] == 4000
    assert "budget" not in doc["settings"]["pipeline"]  # one home: [expansion] budget
    assert set(doc["methods"]["lqr"]["slices"]) == {"x1,x2"}
    # lqr ellipse x1^2 + 2 x2^2 <= 0.1: area pi * 0.1 / sqrt(2) of the 2 x 2 window
    exact = 100 * np.pi * 0.1 / np.sqrt(2) / 4
    m = doc["methods"]["lqr"]
    assert abs(m["mean_pct"] - exact) < 4 * m["slices_stderr"]["x1,x2"]
    assert m["grid"]["x1,x2"]["lo"] <= exact <= m["grid"]["x1,x2"]["hi"]


def test_truth_coverage_and_false_inclusion(run_dir):
    doc = results.read(run_dir)
    truth_pct = 100 * np.pi * TRUE_R**2 / 4
    assert doc["truth"]["slices"]["x1,x2"] == pytest.approx(truth_pct, abs=2.0)
    lqr = doc["methods"]["lqr"]["truth"]["slices"]["x1,x2"]
    assert lqr["false_inclusion_pct"] == 0.0 and 0 < lqr["coverage_pct"] < 30
    neural = doc["methods"]["neural"]["truth"]
    annulus = 100 * np.pi * (0.81 - TRUE_R**2) / 4
    assert neural["slices"]["x1,x2"]["false_inclusion_pct"] == pytest.approx(annulus, abs=1.5)
    assert neural["slices"]["x1,x2"]["coverage_pct"] == 100.0
    assert neural["box"]["false_inclusion_pct"] > 0
    assert (run_dir / "truth" / "slice_x1_x2.npz").exists() and (run_dir / "truth" / "box.npz").exists()


def test_regions_load_back_and_match(run_dir):
    doc = results.read(run_dir)
    X = np.random.default_rng(1).uniform(-1, 1, (3000, 2))
    for name in ("lqr", "neural", "proposed"):
        region = certroa.load_region(run_dir / doc["methods"][name]["region"])
        assert region.n == 2
        inside = region.contains(X)
        assert 0 < inside.sum() < len(X)
    lqr = certroa.load_region(run_dir / "regions" / "lqr.npz")
    assert np.array_equal(lqr.contains(X), X[:, 0] ** 2 + 2 * X[:, 1] ** 2 <= 0.1)


def test_tables_and_figures(run_dir):
    text = (run_dir / "tables.md").read_text()
    assert "Ground truth" in text and "(2.23)" in text and "(44.63)" in text  # paper values side by side
    assert "failed" in text
    for f in ("roa_comparison.png", "coverage_vs_queries.png", "case_bars.png"):
        assert (run_dir / "figures" / f).stat().st_size > 10_000


def test_same_seed_same_results_other_seed_differs(tmp_path, run_dir):
    a = results.read(run_dir)
    run_pipeline("case1", tmp_path / "b", cfg(figures=False), impls=fake_impls(), oracle=oracle())
    b = results.read(tmp_path / "b")
    a["settings"]["pipeline"]["figures"] = b["settings"]["pipeline"]["figures"]
    a["settings"]["case_settings"]["pipeline"]["figures"] = b["settings"]["case_settings"]["pipeline"]["figures"]
    assert results.comparable(a) == results.comparable(b)
    run_pipeline("case1", tmp_path / "c", cfg(figures=False, seed=1), impls=fake_impls(), oracle=oracle())
    c = results.read(tmp_path / "c")
    assert c["methods"]["proposed"]["mean_pct"] != b["methods"]["proposed"]["mean_pct"]


def test_a_failing_method_is_recorded_and_the_run_goes_on(tmp_path):
    impls = fake_impls()

    def broken(system, config, context):
        raise RuntimeError("solver exploded")

    impls["neural"] = broken
    run_pipeline("case1", tmp_path, cfg(figures=False, truth=False), impls=impls, oracle=oracle())
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["methods"]["neural"]["status"] == "failed"
    assert "solver exploded" in doc["methods"]["neural"]["error"]
    assert doc["methods"]["proposed"]["status"] == "estimated" and doc["truth"] is None


def test_smoke_preset_and_flags(tmp_path):
    system = certroa.load_case("case1")
    c = PipelineConfig.build(system, smoke=True)
    assert c.run.samples == 20_000 and c.settings.expansion.budget == 30 and c.settings.expansion.iterations == 5
    assert PipelineConfig.build(system, smoke=True, budget=7).settings.expansion.budget == 7  # explicit flags win
    plain = PipelineConfig.build(system, seed=4)
    assert plain.settings.expansion.budget == system.settings.expansion.budget  # the case's [expansion] budget
    assert plain.settings.neural.seed == plain.settings.certificate.seed == plain.settings.expansion.seed == 4
    with pytest.raises(certroa.CertroaError, match="methods must be"):
        PipelineConfig.build(system, methods="lqr,magic")
    with pytest.raises(certroa.CertroaError, match="unknown"):
        PipelineConfig.build(system, budgett=3)
    with pytest.raises(certroa.CertroaError, match="built for case 'case1'"):  # its stage settings are case1's
        run_pipeline("case2", tmp_path / "other", plain)
    assert not (tmp_path / "other").exists()
