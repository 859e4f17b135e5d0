"""`certroa truth`: npz schema, [i, j] indexing, box samples, png, window override, CASE as a TOML path."""

import json
from importlib import resources

import numpy as np

from certroa.certificates import sep_neighbourhood
from certroa.cli import main
from certroa.oracle import OracleSettings, SimulationOracle
from certroa.systems import load_case


def test_slice_npz_schema_and_orientation(tmp_path, cases):
    out = tmp_path / "map.npz"
    assert main(["truth", "case2", "--slice", "x1,x3", "--grid", "9", "--out", str(out), "--png"]) == 0
    d = np.load(out)
    labels, axis = d["labels"], d["axis"]
    assert labels.shape == (9, 9) and labels.dtype == np.int8 and set(np.unique(labels)) == {0, 1}
    assert np.allclose(axis, np.linspace(-0.8, 0.8, 9)) and d["pair"].tolist() == [0, 2]
    meta = json.loads(str(d["settings"]))
    assert meta["rho_max"] == 5.0 and meta["eps_s"] == 0.05 and meta["t_max"] == float(d["t_max"]) > 100
    assert meta["safe_region"] == "sep_neighbourhood" and meta["queries"] == 81
    # [i, j] = (x1 = axis[i], x3 = axis[j]): the map is not symmetric, so a transposed map would fail
    assert not np.array_equal(labels, labels.T)
    s = cases["case2"]
    ij = np.argwhere(labels != labels.T)[:6]
    X = np.zeros((len(ij), 4))
    X[:, 0], X[:, 2] = axis[ij[:, 0]], axis[ij[:, 1]]
    direct = SimulationOracle(s).label(X, safe_region=sep_neighbourhood(s)).labels
    assert np.array_equal(direct, labels[ij[:, 0], ij[:, 1]])
    png = out.with_suffix(".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_box_window_and_toml_path(tmp_path):
    src = (resources.files("certroa.cases") / "case1.toml").read_text()
    case = tmp_path / "mycase.toml"
    case.write_text(src.replace("window = 1.0", "window = 0.3") + "\n[oracle]\nt_max = 30.0\n")
    out = tmp_path / "box.npz"
    assert main(["truth", str(case), "--box", "50", "--seed", "3", "--out", str(out)]) == 0
    d = np.load(out)
    assert d["X"].shape == (50, 2) and d["labels"].shape == (50,) and d["labels"].dtype == np.int8
    assert np.abs(d["X"]).max() <= 0.3 and float(d["window"]) == 0.3 and float(d["t_max"]) == 30.0
    # the labels are the oracle's for exactly these states and settings
    s = load_case(case)
    ref = SimulationOracle(s, OracleSettings(t_max=30.0)).label(d["X"], safe_region=sep_neighbourhood(s))
    assert np.array_equal(ref.labels, d["labels"])
    out2 = tmp_path / "slice.npz"
    assert main(["truth", str(case), "--slice", "x1,x2", "--grid", "5", "--window", "2.5", "--no-safe-region",
                 "--out", str(out2)]) == 0
    d2 = np.load(out2)
    assert d2["axis"][0] == -2.5 and d2["axis"][-1] == 2.5
    assert json.loads(str(d2["settings"]))["safe_region"] is None
    assert 0 < d2["labels"].mean() < 1


def test_bad_slice_is_a_clean_error(tmp_path, capsys):
    assert main(["truth", "case1", "--slice", "x1,x7", "--out", str(tmp_path / "m.npz")]) == 2
    assert "x1..x2" in capsys.readouterr().err
