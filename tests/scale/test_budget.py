"""Budget by dimension: a Lyapunov stage whose verifier cannot cover its first grid within its cell budget is
skipped with the reason (never left to run), and the expansion still grows from the SEP ellipsoid in high n."""

import json

import numpy as np
import pytest

from certroa.active.initial_data import core_samples, ellipsoid_samples
from certroa.certificates import lqr_matrix, sep_neighbourhood
from certroa.certificates.budget import first_grid_cells, unaffordable
from certroa.certificates.quadratic import QuadraticCandidate
from certroa.certificates.verifier import verify_level
from certroa.pipeline import PipelineConfig, run_pipeline
from certroa.pipeline.report import format_tables
from certroa.regions import QuadraticSublevel
from certroa.settings import VerifierSettings
from certroa.systems import ring_network


def test_rule_reads_the_dimension_and_the_budget_only():
    vs = VerifierSettings()  # initial_split 4, max_cells 1e6
    assert first_grid_cells(9, vs) == 4.0**9 and unaffordable(9, vs) is None
    why = unaffordable(10, vs, "the LQR certificate")
    assert why.startswith("the LQR certificate cannot finish at n = 10") and "4^10" in why and "1000000" in why
    assert unaffordable(18, VerifierSettings(initial_split=2, max_cells=300_000)) is None  # 2^18 = 262144
    assert unaffordable(18, VerifierSettings(initial_split=2, max_cells=200_000)) is not None


def test_the_verifier_answers_inconclusive_at_once_when_its_first_grid_is_over_budget():
    s = ring_network(6)  # n = 10: 4^10 first cells > 1e6 (building the grid would take 80 MB; n = 18 terabytes)
    v = verify_level(s, QuadraticCandidate(lqr_matrix(s, "lyap")), 1e-3, exclude=sep_neighbourhood(s))
    assert v.status == "inconclusive" and "initial_split^n = 4^10" in v.reason
    assert v.n_cells == 0 and not v.proven


def test_pipeline_records_a_skipped_method_with_its_reason(tmp_path):
    s = ring_network(6)
    config = PipelineConfig.build(s, methods="lqr,quadratic,neural", samples=500, grid=0, box_samples=0,
                                  figures=False, progress=False)
    doc = run_pipeline(s, tmp_path, config)
    for m in ("lqr", "quadratic", "neural"):
        e = doc["methods"][m]
        assert e["status"] == "skipped" and "cannot finish at n = 10" in e["error"] and e["region"] is None
        assert doc["timings"]["methods"][m] < 5  # nothing ran (no SDP, no training, no cells)
    assert json.loads((tmp_path / "results.json").read_text())["methods"]["lqr"]["status"] == "skipped"
    text = format_tables(doc)
    assert "skipped: the LQR certificate cannot finish at n = 10" in text
    assert doc["complete"]


@pytest.mark.parametrize("n", [2, 18])
def test_ellipsoid_samples_are_inside_and_spread(n):
    rng = np.random.default_rng(0)
    A = rng.standard_normal((n, n))
    P, c = A @ A.T + n * np.eye(n), 0.3
    X = ellipsoid_samples(P, c, 2000, rng)
    v = np.einsum("mi,ij,mj->m", X, P, X)
    assert X.shape == (2000, n) and np.all(v <= c)
    # uniform in the ellipsoid: V / c is distributed as U^(2/n), whose mean is n / (n + 2)
    assert abs(np.mean(v / c) - n / (n + 2)) < 0.02


def test_core_samples_of_an_ellipsoid_in_18_d():
    rng = np.random.default_rng(1)
    P = np.diag(np.linspace(1.0, 50.0, 18))
    core = QuadraticSublevel(P, 0.01)  # fills ~1e-9 of its bounding box: rejection alone draws nothing
    X = core_samples(core, 30, rng)
    assert X.shape == (31, 18) and np.all(core.contains(X)) and np.all(X[0] == 0)
