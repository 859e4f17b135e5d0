"""The shipped ieee39 case: built by `certroa import` from pandapower's case39, SEP = the power-flow point."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import certroa
from certroa.systems.case_file import resolve
from certroa.systems.modes import weak_mode_slices

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

GFM = Path(__file__).parents[2] / "examples" / "networks" / "ieee39_gfm.toml"


@pytest.fixture(scope="module")
def ieee39():
    return certroa.load_case("ieee39")


def test_ieee39_is_ten_units_with_a_hurwitz_sep(ieee39):
    assert ieee39.n == 18 and ieee39.meta["N"] == 10 and len(ieee39.meta["buses"]) == 39
    assert np.max(np.abs(ieee39.eigenvalues.real + 0.05)) < 1e-8  # uniform D/M = 0.1: every mode at -0.05
    assert ieee39.meta["units"][-1]["H"] == 500.0                   # the heaviest unit is the eliminated one


def test_ieee39_slices_follow_the_rule_stated_in_the_file(ieee39):
    pairs, _ = weak_mode_slices(ieee39)
    assert ieee39.evaluation.slices == tuple(pairs) and len(pairs) == 6
    assert ieee39.evaluation.window == 0.8


def test_ieee39_sep_reproduces_the_pandapower_power_flow(ieee39):
    pn = pytest.importorskip("pandapower.networks", reason="pandapower is the extra certroa[network]")
    from power_flow_reference import expected_coi_angles

    table = tomllib.loads(GFM.read_text())
    expected = expected_coi_angles(pn.case39(), table)
    assert np.max(np.abs(np.array(ieee39.meta["sep_angles"]) - expected)) < 1e-8


def test_ieee39_file_is_what_the_import_writes():
    pytest.importorskip("pandapower", reason="pandapower is the extra certroa[network]")
    from certroa.interop.import_network import import_network

    shipped = tomllib.loads(resolve("ieee39").read_text())
    assert import_network("pandapower:case39", GFM, name="ieee39").doc == shipped


@pytest.mark.slow
def test_cli_info_ieee39():
    out = subprocess.run([sys.executable, "-m", "certroa", "info", "ieee39"], capture_output=True, text=True,
                         check=True, timeout=300)
    assert "n         18" in out.stdout and out.stdout.count("-0.05000000") == 18
