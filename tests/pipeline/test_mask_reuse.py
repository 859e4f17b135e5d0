"""The run's mask cache changes nothing but the time: the same results.json (timings aside) with and without it,
and with it every region answers each point set of the run once."""

import pytest

import certroa
from certroa.active.readout import LCBReadout
from certroa.evaluation import masks
from certroa.pipeline import MethodOutput, PipelineConfig, results, run_pipeline
from certroa.pipeline import run as run_module
from tests.pipeline.stored_run import disc_oracle, impls, readout


class SpyReadout(LCBReadout):
    """The stored run's LCB readout, recording every point set it is asked about (by content)."""

    type_name = LCBReadout.type_name  # saved and loaded as a plain readout

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.asked: list = []

    def _contains(self, X):
        if X.shape[0] >= masks.MIN_ROWS:
            self.asked.append(masks.digest(X))
        return super()._contains(X)


def _run(out, cache_on: bool, monkeypatch) -> tuple[dict, SpyReadout]:
    spy = {}
    base = impls()

    def proposed(system, config, context):
        r = readout(system, context["regions"]["lqr"])
        spy["r"] = SpyReadout(r.posterior, r.core, r.half_width, r.beta, r.gamma, r.max_depth, name="proposed")
        return MethodOutput(spy["r"], queries=20, history=[{"queries": 0, "mean_pct": 1.0}], summary={"core": "lqr"},
                            artifacts={"posterior": r.posterior, "queries": r.posterior.X[:20]})

    monkeypatch.setattr(run_module, "MaskCache", lambda: masks.MaskCache(enabled=cache_on))
    system = certroa.load_case("case1")
    config = PipelineConfig.build(system, methods="lqr,neural,proposed", samples=500, grid=6, box_samples=200,
                                  truth=True, truth_grid=15, truth_box=100, figure_grid=21, progress=False,
                                  figures=True, smoke=True, budget=20, audit_samples=0)
    doc = run_pipeline(system, out, config, impls={**base, "proposed": proposed}, oracle=disc_oracle(system.n))
    return doc, spy["r"]


pytestmark = pytest.mark.slow  # two small runs with figures (the trajectories are simulated)


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    try:
        on = _run(tmp_path_factory.mktemp("on"), True, mp)
        off = _run(tmp_path_factory.mktemp("off"), False, mp)
    finally:
        mp.undo()
    return on, off


def test_the_same_results_with_and_without_the_cache(both):
    (on, _), (off, _) = both
    a, b = results.comparable(on), results.comparable(off)
    assert a == b
    assert on["methods"]["proposed"]["truth"]["slices"]["x1,x2"]["coverage_pct"] > 0  # a real comparison was made


def test_each_point_set_is_asked_once_with_the_cache(both):
    (on, spy_on), (off, spy_off) = both
    assert len(spy_on.asked) == len(set(spy_on.asked))
    # without it the figures ask the readout about the same raster twice (comparison figure and GP figure)
    assert len(spy_off.asked) > len(set(spy_off.asked)) and set(spy_off.asked) == set(spy_on.asked)
    stats = on["timings"]["contains"]["proposed"]
    assert stats["rows_served"] == 21 * 21 and stats["rows_evaluated"] > stats["rows_served"]


def test_timings_give_wall_cpu_and_peak_memory_per_stage(both):
    (on, _), _ = both
    t = on["timings"]
    for stage in ("evaluation", "truth", "comparison", "figures", "tables"):
        assert t["stages"][stage] >= 0 and t["stages_cpu"][stage] >= 0
        assert t["peak_mb"]["stages"][stage] > 10  # a Python process with numpy holds more than 10 MB
    assert set(t["peak_mb"]["methods"]) == {"lqr", "neural", "proposed"}
    assert t["peak_mb"]["run"] >= max(t["peak_mb"]["stages"].values())
    assert t["total_cpu_s"] > 0
