"""NeuralSublevel: save / load round trip through certroa.load_region; settings validation."""

import numpy as np
import pytest

import certroa
from certroa.certificates.neural import NeuralSettings, NeuralSublevel
from certroa.certificates.neural.network import LyapunovNet
from certroa.errors import ConfigError


def test_round_trip(tmp_path, rng):
    net = LyapunovNet(3, (6, 5), seed=2).arrays()
    X = rng.uniform(-0.5, 0.5, (2000, 3))
    c = float(np.median(net.value(X)))
    reg = NeuralSublevel(net, c, -0.4 * np.ones(3), 0.4 * np.ones(3), kind="reference", status="inconclusive",
                         evidence={"level": c, "widths": [6, 5]})
    back = certroa.load_region(reg.save(tmp_path / "neural"))
    assert isinstance(back, NeuralSublevel) and back.status == "inconclusive" and back.kind == "reference"
    inside = reg.contains(X)
    assert 0 < inside.sum() < X.shape[0]  # the level cuts the sample: the comparison below can fail
    assert np.array_equal(back.contains(X), inside)
    assert np.array_equal(back.value(X), reg.value(X))
    assert back.evidence["widths"] == [6, 5] and back.c == c
    # the domain box is part of the region: a state with V <= c outside the box is not contained
    far = np.array([[0.45, 0.0, 0.0]])
    back_box = NeuralSublevel(net, 1e9, -0.4 * np.ones(3), 0.4 * np.ones(3), kind="reference", status="inconclusive")
    assert not back_box.contains(far)[0]


def test_verified_kind_needs_verified_status():
    net = LyapunovNet(2, (4,), seed=0).arrays()
    with pytest.raises(ConfigError):
        NeuralSublevel(net, 1.0, -np.ones(2), np.ones(2), kind="verified", status="refuted")


def test_settings_from_case_table_and_errors(cases):
    system = cases["case1"]
    s = NeuralSettings.from_system(system, R=0.7, widths=[4, 4])
    assert s.R == 0.7 and s.widths == (4, 4)
    with pytest.raises(ConfigError, match="unknown"):
        NeuralSettings.from_system(system, radius=0.5)
    with pytest.raises(ConfigError):
        NeuralSettings(R=-1.0)
