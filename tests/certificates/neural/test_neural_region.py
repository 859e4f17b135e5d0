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


def test_settings_resolve_by_dimension(cases):
    from certroa.settings.neural import BY_DIMENSION, DEFAULTS_BY_DIMENSION
    from certroa.systems import generic

    s = NeuralSettings()
    assert s.training == "auto" and not s.resolved and s.widths is None
    two, four = s.resolve(cases["case1"]), s.resolve(cases["case2"])
    big = s.resolve(generic(lambda x: -x, 18, name="n18"))  # a 10-unit network's dimension
    assert two.resolved and {k: getattr(two, k) for k in BY_DIMENSION} == DEFAULTS_BY_DIMENSION[1]
    assert {k: getattr(four, k) for k in BY_DIMENSION} == DEFAULTS_BY_DIMENSION[3]
    assert {k: getattr(big, k) for k in BY_DIMENSION} == DEFAULTS_BY_DIMENSION[6]
    assert two.resolve(cases["case1"]) == two  # resolving twice changes nothing
    # a value given (by the case file or the caller) wins over the rule, field by field
    mine = NeuralSettings(training="lyapunov", widths=(4,)).resolve(cases["case1"])
    assert mine.training == "lyapunov" and mine.widths == (4,) and mine.steps == DEFAULTS_BY_DIMENSION[1]["steps"]
    assert NeuralSettings.from_system(cases["case3"]).resolve(cases["case3"]).widths == (8, 8)  # case3.toml
    with pytest.raises(ConfigError, match="training"):
        NeuralSettings(training="newton")
    with pytest.raises(ConfigError, match="hidden layer"):
        NeuralSettings(widths=())
    with pytest.raises(ConfigError, match="R_window"):
        NeuralSettings(R_window=-1.0)
