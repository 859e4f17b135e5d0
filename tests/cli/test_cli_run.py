"""`certroa run / report / check` from the command line, on the real stages in smoke mode."""

import numpy as np
import pytest

from certroa.cli import main
from certroa.pipeline import results


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    import torch

    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("cli") / "case1"
    rc = main(["run", "case1", "--out", str(out), "--smoke", "--truth", "--methods", "proposed", "--quiet",
               "--seed", "3"])
    assert rc == 0
    return out


def test_run_writes_every_file(smoke_run, capsys):
    doc = results.read(smoke_run)
    assert doc["smoke"] is True and doc["seed"] == 3
    m = doc["methods"]["proposed"]
    assert m["status"] == "estimated", m  # a failed method is a failed run (issue #20: no status accepted blindly)
    assert (smoke_run / m["region"]).exists()
    assert 0 < m["queries"] <= 30
    assert 0 < m["truth"]["slices"]["x1,x2"]["coverage_pct"] <= 100
    assert doc["truth"]["slices"]["x1,x2"] > 0
    assert (smoke_run / "tables.md").read_text().startswith("## case1")
    assert (smoke_run / "figures" / "roa_comparison.png").exists()


def test_report_prints_the_tables(smoke_run, capsys):
    assert main(["report", str(smoke_run), "--bars", str(smoke_run / "bars.png")]) == 0
    out = capsys.readouterr().out
    assert "Ground truth" in out and "(44.63)" in out
    assert (smoke_run / "bars.png").exists()


def test_check_reports_claimed_and_stable(smoke_run, tmp_path, capsys):
    doc = results.read(smoke_run)
    if doc["methods"]["proposed"]["status"] != "estimated":
        pytest.fail(f"proposed did not run: {doc['methods']['proposed']['error']}")
    pts = tmp_path / "pts.csv"
    pts.write_text("x1,x2\n0.0,0.01\n0.95,0.95\n")
    csv = tmp_path / "out.csv"
    rc = main(["check", str(smoke_run / "regions" / "proposed.npz"), "--points", str(pts), "--out", str(csv)])
    out = capsys.readouterr().out
    assert "claimed (inside the region): " in out
    table = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    assert table[0, 1] == 1 and table[0, 2] == 1  # a state next to the SEP is claimed and stable
    assert rc == (1 if np.any((table[:, 1] == 1) & (table[:, 2] == 0)) else 0)


def test_check_without_a_case_says_how(tmp_path, capsys):
    from certroa.regions import Ball

    path = Ball(0.3, 2).save(tmp_path / "b.npz")
    np.save(tmp_path / "p.npy", np.zeros((2, 2)))
    assert main(["check", str(path), "--points", str(tmp_path / "p.npy")]) == 2
    assert "--case" in capsys.readouterr().err
    assert main(["check", str(path), "--points", str(tmp_path / "p.npy"), "--no-oracle"]) == 0


def test_bad_flags_are_reported(tmp_path, capsys):
    assert main(["run", "case1", "--methods", "lqr,magic", "--out", str(tmp_path)]) == 2
    assert "methods must be" in capsys.readouterr().err
    assert main(["report", str(tmp_path / "nothing")]) == 2


def test_same_seed_same_results_json(tmp_path):
    """Two real runs (LQR certificate, Monte Carlo, truth) with the same flags agree up to wall times."""
    docs = []
    for k in range(2):
        out = tmp_path / f"r{k}"
        assert main(["run", "case1", "--out", str(out), "--smoke", "--truth", "--methods", "lqr", "--quiet",
                     "--no-figures"]) == 0
        docs.append(results.read(out))
    assert results.comparable(docs[0]) == results.comparable(docs[1])
    assert docs[0]["methods"]["lqr"]["status"] == "verified"
    assert docs[0]["methods"]["lqr"]["truth"]["slices"]["x1,x2"]["false_inclusion_pct"] == 0.0
