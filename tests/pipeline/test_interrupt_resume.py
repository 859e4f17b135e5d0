"""results.json is written after every method and on Ctrl-C (missing methods marked), `resume` continues a run and
refuses one of another system, case file or settings; the provenance block is left out of the comparison."""

from __future__ import annotations

import json

import numpy as np
import pytest

import certroa
from certroa.errors import ConfigError
from certroa.oracle import FunctionOracle, OracleSettings
from certroa.pipeline import MethodOutput, PipelineConfig, results, run_pipeline
from certroa.pipeline.provenance import DEPENDENCIES
from certroa.pipeline.report import format_tables
from certroa.regions import Ball


def _oracle():
    return FunctionOracle(lambda x: int(np.linalg.norm(x) < 0.7), 2, OracleSettings(t_max=10.0), chunk_size=100_000)


def _cfg(system, **kw):
    base = dict(samples=2000, grid=0, box_samples=500, truth=False, figures=False, progress=False,
                methods="lqr,quadratic,neural")
    base.update(kw)
    return PipelineConfig.build(system, **base)


def _impls(calls, interrupt_at=None):
    def method(name, r):
        def run(system, config, context):
            calls.append(name)
            if name == interrupt_at:
                raise KeyboardInterrupt
            return MethodOutput(Ball(r, 2, name=name), summary={"r": r})
        return run
    return {"lqr": method("lqr", 0.2), "quadratic": method("quadratic", 0.3), "neural": method("neural", 0.4)}


@pytest.fixture(scope="module")
def case1():
    return certroa.load_case("case1")


def test_ctrl_c_writes_the_finished_methods_and_resume_runs_the_rest(case1, tmp_path):
    calls = []
    with pytest.raises(KeyboardInterrupt):
        run_pipeline(case1, tmp_path, _cfg(case1), impls=_impls(calls, interrupt_at="quadratic"), oracle=_oracle())
    doc = results.read(tmp_path)
    assert doc["complete"] is False and calls == ["lqr", "quadratic"]
    assert doc["methods"]["lqr"]["status"] == "inconclusive" and doc["methods"]["lqr"]["mean_pct"] > 0
    assert [doc["methods"][m]["status"] for m in ("quadratic", "neural")] == ["missing", "missing"]
    assert "| missing |" in format_tables(doc)  # `certroa report` reads a partial run too
    calls.clear()
    done = run_pipeline(case1, tmp_path, _cfg(case1), impls=_impls(calls), oracle=_oracle(), resume=True)
    assert calls == ["quadratic", "neural"] and done["complete"] is True  # lqr is not run again
    assert done["methods"]["lqr"] == doc["methods"]["lqr"]
    fresh = run_pipeline(case1, tmp_path / "fresh", _cfg(case1), impls=_impls([]), oracle=_oracle())
    assert results.comparable(json.loads((tmp_path / "results.json").read_text()))["methods"] == \
        results.comparable(fresh)["methods"]


def test_resume_refuses_another_system_case_or_settings(case1, tmp_path):
    run_pipeline(case1, tmp_path, _cfg(case1), impls=_impls([]), oracle=_oracle())
    with pytest.raises(ConfigError, match="settings differ.*seed"):
        run_pipeline(case1, tmp_path, _cfg(case1, seed=5), impls=_impls([]), oracle=_oracle(), resume=True)
    pend = certroa.systems.from_equations(["x2", "-sin(x1) - 0.5*x2"], name="case1")  # same name and n
    with pytest.raises(ConfigError, match="another system"):
        run_pipeline(pend, tmp_path, _cfg(pend), impls=_impls([]), oracle=_oracle(), resume=True)
    with pytest.raises(ConfigError, match="no results file"):
        run_pipeline(case1, tmp_path / "empty", _cfg(case1), impls=_impls([]), oracle=_oracle(), resume=True)


def test_provenance_is_recorded_and_not_compared(case1, tmp_path):
    doc = run_pipeline(case1, tmp_path, _cfg(case1, methods="lqr"), impls=_impls([]), oracle=_oracle(),
                       command=["certroa", "run", "case1"])
    prov = doc["provenance"]
    assert set(prov["dependencies"]) == set(DEPENDENCIES) and prov["dependencies"]["numpy"] == np.__version__
    assert prov["certroa"] == certroa.__version__ and prov["command"] == ["certroa", "run", "case1"]
    assert prov["timestamp"].endswith("+00:00") and prov["machine"]["cpus"] >= 1
    other = {**doc, "provenance": {**prov, "timestamp": "1970-01-01T00:00:00+00:00"}, "timings": {}}
    assert results.comparable(other) == results.comparable(doc)
    assert doc["system"]["fingerprint"] == case1.fingerprint and doc["system"]["case"]["text"].startswith("#")
