"""One exit-code table for every sub-command (README): 0 success, 1 a claim refuted, 2 bad input, 3 a method failed,
4 internal error, 130 interrupted; every error is one short line naming the fix, never a traceback."""

from __future__ import annotations

import json

import numpy as np
import pytest

from certroa.cli import EXIT_CODES, main
from certroa.pipeline import results

PENDULUM = 'name = "pend"\n[system]\nkind = "generic"\nequations = ["x2", "-sin(x1) - 0.5*x2"]\n'
# fabs: Lipschitz only, so the SEP neighbourhood (second derivatives) cannot be certified and the lqr method fails
KINKED = 'name = "kinked"\n[system]\nkind = "generic"\nequations = ["x2", "-sin(x1) - 0.5*x2 - 0.1*x1*fabs(x1)"]\n'
FAST = ["--methods", "lqr", "--smoke", "--no-figures", "--quiet", "--samples", "2000"]


def _case(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _short(err: str) -> None:
    assert "Traceback" not in err and err.strip(), err
    assert len(err.strip().splitlines()) <= 4 and max(len(line) for line in err.splitlines()) < 400, err


def test_the_table():
    assert EXIT_CODES == {"success": 0, "refuted": 1, "bad_input": 2, "failed": 3, "internal": 4, "interrupted": 130}


def test_run_exits_3_when_a_method_failed(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", _case(tmp_path, KINKED), "--out", str(out), *FAST]) == 3
    err = capsys.readouterr().err
    assert "1 method(s) failed: lqr" in err
    doc = results.read(out)
    assert doc["methods"]["lqr"]["status"] == "failed" and "fabs" in doc["methods"]["lqr"]["error"]
    assert doc["complete"] is True


def test_a_wrong_type_in_a_stage_table_is_bad_input(tmp_path, capsys):
    case = _case(tmp_path, PENDULUM + '[expansion]\nbudget = "forty"\n')
    out = tmp_path / "run"
    assert main(["run", case, "--out", str(out), *FAST]) == 2
    err = capsys.readouterr().err
    _short(err)
    assert "budget" in err and "forty" in err
    assert not out.exists()  # refused before any work


def test_internal_errors_are_one_line(monkeypatch, capsys):
    import certroa.commands.info as info

    def broken(_):
        raise RuntimeError("a bug")

    monkeypatch.setattr(info, "load_case", broken)
    assert main(["info", "case1"]) == 4
    err = capsys.readouterr().err
    _short(err)
    assert "internal error" in err and "CERTROA_DEBUG" in err


def test_interrupted_run_exits_130_and_says_how_to_resume(monkeypatch, tmp_path, capsys):
    import certroa.pipeline

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(certroa.pipeline, "run_pipeline", interrupted)
    assert main(["run", "case1", "--out", str(tmp_path / "r"), *FAST]) == 130
    assert "--resume" in capsys.readouterr().err


def test_usage_errors_are_bad_input(capsys):
    assert main(["run"]) == 2
    assert main(["frobnicate"]) == 2
    assert main(["--version"]) == 0


def test_check_distinguishes_bad_points_from_an_unstable_claim(tmp_path, capsys):
    from certroa.regions import Ball

    region = Ball(6.0, 2, name="too_big").save(tmp_path / "ball.npz")  # a claim far beyond the pendulum's ROA
    bad = tmp_path / "bad.csv"
    bad.write_text("x1,x2\n0.1,0.1\n0.2,oops\n")
    assert main(["check", str(region), "--points", str(bad), "--case", _case(tmp_path, PENDULUM)]) == 2
    assert "line 3" in capsys.readouterr().err
    pts = tmp_path / "pts.csv"
    pts.write_text("x1,x2\n0.1,0.0\n0.0,5.5\n")  # the second state starts outside rho_max: unstable
    assert main(["check", str(region), "--points", str(pts), "--case", _case(tmp_path, PENDULUM)]) == 1
    assert "claimed but UNSTABLE:        1" in capsys.readouterr().out


@pytest.fixture(scope="module")
def pendulum_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("own_case")
    case = d / "my_pendulum.toml"
    case.write_text(PENDULUM)
    out = d / "run"
    assert main(["run", str(case), "--out", str(out), *FAST]) == 0
    return case, out


def test_results_and_regions_record_the_system_and_its_case_file(pendulum_run):
    case, out = pendulum_run
    doc = json.loads((out / "results.json").read_text())
    sysrec = doc["system"]
    assert sysrec["case"]["path"] == str(case.resolve()) and sysrec["case"]["text"] == PENDULUM
    assert len(sysrec["fingerprint"]) == 64 and doc["methods"]["lqr"]["proof"]["kind"] == "verifier"
    with np.load(out / "regions" / "lqr.npz", allow_pickle=False) as z:
        origin = json.loads(str(z["__meta__"]))["origin"]
    assert origin == sysrec


def test_check_finds_a_users_case_from_the_region(pendulum_run, tmp_path, capsys):
    case, out = pendulum_run
    pts = tmp_path / "pts.npy"
    np.save(pts, np.array([[0.01, 0.0], [0.02, 0.01]]))
    region = str(out / "regions" / "lqr.npz")
    assert main(["check", region, "--points", str(pts)]) == 0
    assert "system 'pend'" in capsys.readouterr().out
    moved = case.with_suffix(".bak")
    case.rename(moved)  # the case file is gone: the text stored in the region file is used
    try:
        assert main(["check", region, "--points", str(pts)]) == 0
    finally:
        moved.rename(case)
    other = _case(tmp_path, PENDULUM.replace("0.5*x2", "0.4*x2"), "other.toml")  # same n, another system
    assert main(["check", region, "--points", str(pts), "--case", other]) == 2
    err = capsys.readouterr().err
    _short(err)
    assert "made for another system" in err and "omit --case" in err


def test_verify_fits_the_table(tmp_path, capsys):
    case = _case(tmp_path, PENDULUM)
    assert main(["verify", case, "--V", "x1**2 + x1*x2 + 2*x2**2", "--level", "0.05"]) == 0
    assert main(["verify", case, "--V", "x1**2 + x1*x2 + 2*x2**2", "--level", "0.05", "--max-cells", "10"]) == 3
    assert main(["verify", case, "--V", "x1**2 + x2**2", "--level", "0.4"]) == 1  # Vdot > 0 at (0.55, 0.05)
    assert main(["verify", case, "--V", "x1^2 + import(x2)"]) == 2
    _short(capsys.readouterr().err)
