"""Paths on the command line: checked before any work, printed as written; a non-empty --out needs --force (which
clears the earlier run's outputs) or --resume; `truth --out x.txt` prints the file it really wrote."""

from __future__ import annotations

import numpy as np

from certroa.cli import main
from certroa.pipeline.outputs import check_run_dir, clear_outputs

PENDULUM = 'name = "pend"\n[system]\nkind = "generic"\nequations = ["x2", "-sin(x1) - 0.5*x2"]\n'
FAST = ["--methods", "lqr", "--smoke", "--no-figures", "--quiet", "--samples", "2000"]


def test_out_rules_before_any_work(tmp_path, capsys):
    case = tmp_path / "pend.toml"
    case.write_text(PENDULUM)
    a_file = tmp_path / "notes.txt"
    a_file.write_text("mine")
    assert main(["run", str(case), "--out", str(a_file), *FAST]) == 2
    assert "is a file" in capsys.readouterr().err
    out = tmp_path / "run"
    (out / "regions").mkdir(parents=True)
    (out / "figures").mkdir()
    (out / "regions" / "neural.npz").write_bytes(b"stale")
    (out / "figures" / "slices.png").write_bytes(b"stale")
    (out / "mine.txt").write_text("kept")
    assert main(["run", str(case), "--out", str(out), *FAST]) == 2
    assert "--force" in capsys.readouterr().err and (out / "regions" / "neural.npz").exists()
    assert main(["run", str(case), "--out", str(out), "--resume", *FAST]) == 2  # nothing to resume there
    assert main(["run", str(case), "--out", str(out), "--force", "--resume", *FAST]) == 2
    capsys.readouterr()
    assert main(["run", str(case), "--out", str(out), "--force", *FAST]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out}/results.json" in printed  # the path as the user wrote it
    assert not (out / "regions" / "neural.npz").exists() and not (out / "figures" / "slices.png").exists()
    assert (out / "regions" / "lqr.npz").exists() and (out / "mine.txt").read_text() == "kept"


def test_library_helpers(tmp_path):
    assert check_run_dir(tmp_path / "new").is_dir()
    (tmp_path / "new" / "results.json").write_text("{}")
    assert check_run_dir(tmp_path / "new", resume=True).is_dir()
    assert [p.name for p in clear_outputs(tmp_path / "new")] == ["results.json"]


def test_truth_prints_the_path_it_wrote(tmp_path, capsys):
    out = tmp_path / "x.txt"
    assert main(["truth", "case1", "--slice", "x1,x2", "--grid", "5", "--out", str(out)]) == 0
    written = tmp_path / "x.txt.npz"
    assert f"-> {written}" in capsys.readouterr().out and written.exists() and not out.exists()
    with np.load(written) as z:
        assert z["labels"].shape == (5, 5)
    assert main(["truth", "case1", "--slice", "x1,x2", "--out", str(tmp_path)]) == 2  # a directory
    assert main(["truth", "case1", "--box", "10", "--png", "--out", str(out)]) == 2  # --png needs --slice
