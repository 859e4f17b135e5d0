"""ExpansionSettings: paper presets, validation at the boundary, case-file table, JSON-able dict."""

import json

import pytest

import certroa
from certroa.active import ExpansionSettings
from certroa.errors import ConfigError


def test_paper_presets():
    st = ExpansionSettings.paper()
    assert (st.beta, st.gamma, st.n_archive, st.n_probes, st.q, st.xi, st.eps_sigma, st.d_div) == (
        3.0, 0.9, 50, 40, 0.1, 0.85, 0.05, 0.15)
    assert (st.preset, st.target, st.acquisition, st.surrogate, st.ard, st.n_traj_unstable) == (
        "paper", "label", "ugfs", "exact", False, 0)
    # the same through a case-file table (values it sets itself win) and through override
    assert ExpansionSettings.from_table({"preset": "paper", "budget": 50}) == ExpansionSettings.paper(budget=50)
    assert ExpansionSettings().override(preset="paper", budget=50) == ExpansionSettings.paper(budget=50)
    assert ExpansionSettings.paper().override(preset="default") == ExpansionSettings()


def test_removed_slice_probes_is_named():
    with pytest.raises(ConfigError, match="slice_probes was removed"):
        ExpansionSettings.from_table({"slice_probes": 0.5})


@pytest.mark.parametrize("bad", [{"gamma": 1.0}, {"xi": 1.5}, {"alpha": 0.0}, {"n_archive": 1},
                                 {"far_scale": 0.5}, {"lengthscale_bounds": (0.5, 0.1)}, {"batch": 0}])
def test_invalid_settings_raise_config_error(bad):
    with pytest.raises(ConfigError):
        ExpansionSettings(**bad)


def test_from_system_and_to_dict():
    system = certroa.load_case("case1")
    st = ExpansionSettings.from_system(system, budget=50, lengthscale_bounds=[0.05, 0.5])
    assert st.budget == 50 and st.lengthscale_bounds == (0.05, 0.5)
    d = json.loads(json.dumps(st.to_dict()))
    assert ExpansionSettings(**{**d, "lengthscale_bounds": tuple(d["lengthscale_bounds"]),
                                "outputscale_bounds": tuple(d["outputscale_bounds"])}) == st
    with pytest.raises(ConfigError, match=r"\[expansion\] unknown key"):
        ExpansionSettings.from_system(system, budgett=3)
