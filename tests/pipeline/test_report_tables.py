"""Tables of a stored run: no empty comparison table without the truth, the core named, CSV and LaTeX beside the
markdown with the same numbers, paper columns only from a `[paper]` table."""

import csv

import pytest
from stored_run import make_run

from certroa.pipeline import results
from certroa.pipeline.report import METHOD_COLUMNS, TRUTH_COLUMNS, format_tables


@pytest.fixture(scope="module")
def no_truth(tmp_path_factory):
    d = tmp_path_factory.mktemp("nt")
    make_run("case1", d, truth=False)
    return d


def test_without_truth_there_is_no_table_of_dashes(no_truth):
    text = (no_truth / "tables.md").read_text()
    assert "against the oracle" not in text and "coverage of truth" not in text
    assert "Every method" in text and "`--truth`" in text
    rows = [ln for ln in text.splitlines() if ln.startswith("| LQR")]
    assert rows and all(ln.count("—") <= 2 for ln in rows)  # queries (none for a certificate) and nothing else empty
    head = text.split("| Method |")[1].splitlines()[0].strip(" |").split(" | ")
    assert head == [c.head for c in METHOD_COLUMNS] + ["wall (s)"]


def test_the_core_and_what_lqr_means_are_said(no_truth):
    text = (no_truth / "tables.md").read_text()
    assert "Proposed, grown from LQR (lyap, Q = I)" in text
    assert "`control.lyap`, Q = I" in text and "not the Riccati P of `control.lqr`" in text
    assert "20.00" not in text and "(44.63)" in text  # case1's [paper] table, in parentheses


def test_csv_and_latex_hold_the_same_numbers(tmp_path_factory, no_truth):
    doc = results.read(no_truth)
    rows = list(csv.DictReader((no_truth / "tables.csv").open()))
    mean = {r["method"]: r for r in rows if r["slice"] == "mean"}
    assert set(mean) == set(doc["methods"])
    assert float(mean["lqr"]["roa_size_pct"]) == doc["methods"]["lqr"]["mean_pct"]
    assert mean["lqr"]["paper_pct"] == "2.23" and mean["proposed"]["core"] == "lqr"
    assert mean["neural"]["status"] == "inconclusive" and mean["lqr"]["coverage_pct"] == ""
    tex = (no_truth / "tables.tex").read_text()
    assert tex.count("\\begin{tabular}") == 2 and "\\toprule" in tex and "$^\\dagger$" in tex
    assert f"{doc['methods']['lqr']['mean_pct']:.2f}" in tex


def test_with_truth_the_oracle_columns_appear(tmp_path):
    doc = make_run("case1", tmp_path / "t", truth=True)
    text = format_tables(doc)
    assert "Every method against the oracle" in text
    assert all(c.head in text for c in TRUTH_COLUMNS) and "Ground truth (oracle)" in text
