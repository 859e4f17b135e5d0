"""The `flow` method of `certroa run`: K is the union of the run's trusted regions (hand-made ones are ignored),
the region carries its flow record, and the proposed readout's share proven by flow is the share of its samples
that lie in the flow region."""

import numpy as np

import certroa
from certroa.certificates import sep_neighbourhood
from certroa.evaluation import slices_of
from certroa.pipeline import MethodOutput, PipelineConfig, results, run_pipeline
from certroa.pipeline.methods.flow import flow_core, proven_share, run_flow
from certroa.regions import Ball, QuadraticSublevel
from certroa.regions.trust import check


def config(system, **kw):
    return PipelineConfig.build(system, progress=False, samples=2000, box_samples=1000, **kw)


def test_core_is_the_union_of_trusted_regions(flow_pendulum):
    sep = sep_neighbourhood(flow_pendulum)
    fake = QuadraticSublevel(np.eye(2), 0.5, name="neural")      # hand-made: kind reference, never a target
    names, K = flow_core(flow_pendulum, {"neural": fake, "lqr": sep})
    assert names == ["lqr"] and K is sep
    names, K = flow_core(flow_pendulum, {"quadratic": sep, "lqr": sep_neighbourhood(flow_pendulum)})
    assert names == ["quadratic", "lqr"] and K.type_name == "union" and check(K, flow_pendulum).ok
    assert flow_core(flow_pendulum, {})[0] == ["sep_neighbourhood"]


def test_run_flow_gives_a_recorded_region(flow_pendulum):
    out = run_flow(flow_pendulum, config(flow_pendulum), {"regions": {}})
    r = out.region
    assert r.kind == "verified" and r.proof.kind == "flow" and check(r, flow_pendulum).ok
    assert out.summary["core"] == ["sep_neighbourhood"] and out.summary["boxes"] == r.n_boxes > 0
    assert out.settings["max_boxes"] == 80


def test_proven_share_counts_the_readout_samples_in_the_flow_region(flow_pendulum):
    slices = slices_of(flow_pendulum)
    inner, outer = Ball(0.3, 2), Ball(0.6, 2)
    share = proven_share(outer, inner, slices, 20_000, seed=0, box=20_000)
    assert abs(share["slices"]["x1,x2"] - 25.0) < 2.0 and abs(share["box_pct"] - 25.0) < 2.0  # (0.3/0.6)^2
    assert proven_share(inner, outer, slices, 5000, seed=0)["mean_pct"] == 100.0
    assert "proven by flow" in share["statement"]


def test_a_run_with_flow_states_the_share_of_the_readout(flow_pendulum, tmp_path):
    def proposed(system, config, context):
        return MethodOutput(Ball(0.5, 2, name="proposed"), queries=0, history=[])

    impls = {"flow": run_flow, "proposed": proposed}
    run_pipeline(flow_pendulum, tmp_path, config(flow_pendulum, methods="flow,proposed", figures=False), impls=impls)
    doc = results.read(tmp_path)
    share = doc["methods"]["proposed"]["summary"]["proven_by_flow"]
    assert doc["methods"]["flow"]["status"] == "verified" and 0 < share["mean_pct"] <= 100
    assert doc["methods"]["flow"]["proof"]["kind"] == "flow"
    back = certroa.load_region(tmp_path / "regions" / "flow.npz")
    assert back.kind == "verified" and check(back, flow_pendulum).ok
    # the share asks the flow region about the evaluation's own sample arrays: every row served by the run's
    # mask cache (asking about the readout's subset of them would evaluate those rows again)
    rows = doc["timings"]["contains"]["flow"]
    assert rows["rows_served"] > 0 and rows["rows_evaluated"] == doc["timings"]["contains"]["proposed"][
        "rows_evaluated"]


def test_proven_share_asks_the_flow_region_only_about_the_sample_arrays(flow_pendulum):
    asked = []

    class Spy(Ball):
        def contains(self, X):
            asked.append(np.asarray(X).shape[0])
            return super().contains(X)

    slices = slices_of(flow_pendulum)
    share = proven_share(Ball(0.6, 2), Spy(0.3, 2), slices, 3000, seed=0, box=1000)
    assert asked == [3000, 1000]   # the slice samples and the box samples, whole
    assert abs(share["slices"]["x1,x2"] - 25.0) < 4.0
