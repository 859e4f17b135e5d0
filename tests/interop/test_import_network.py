"""`certroa import`: power-flow data + GFM table -> a case whose SEP is the power-flow operating point."""

import sys
from pathlib import Path

import numpy as np
import pytest
from power_flow_reference import expected_coi_angles

import certroa
from certroa.errors import CaseError
from certroa.interop.import_network import import_network
from certroa.interop.network_data import matpowercaseframes, read_network_data
from certroa.interop.power_flow import solve_power_flow

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DATA = Path(__file__).parent.parent / "data"

#: A 3-bus PYPOWER case (0-based bus numbers, as PYPOWER writes them): plain lines, charging, a shunt.
PPC = {"baseMVA": 100.0,
       "bus": np.array([[0, 3, 0, 0, 0, 0, 1, 1.03, 0, 230, 1, 1.1, 0.9],
                        [1, 2, 30, 10, 0, 0, 1, 1.01, 0, 230, 1, 1.1, 0.9],
                        [2, 1, 120, 40, 0, 15, 1, 1.0, 0, 230, 1, 1.1, 0.9]], float),
       "gen": np.array([[0, 0, 0, 300, -300, 1.03, 100, 1, 300, 0],
                        [1, 80, 0, 300, -300, 1.01, 100, 1, 300, 0]], float),
       "branch": np.array([[0, 1, 0.01, 0.12, 0.02, 0, 0, 0, 0, 0, 1],
                           [0, 2, 0.02, 0.15, 0.03, 0, 0, 0, 0, 0, 1],
                           [1, 2, 0.015, 0.1, 0.0, 0, 0, 0, 0, 0, 1]], float)}
GFM = {"source": "test values", "D_over_M": 0.1,
       "generator": [{"bus": 1, "H": 6.0, "X_int": 0.1}, {"bus": 2, "H": 4.0, "X_int": 0.15}]}


def _unit_accelerations(system):
    """P_i - Pe_i of every unit at the SEP, from the reduced admittance the model carries."""
    G, B = np.array(system.meta["Y"]["G"]), np.array(system.meta["Y"]["B"])
    E = np.array([u["E"] for u in system.meta["units"]]) * np.exp(1j * np.array(system.meta["sep_angles"]))
    return np.array([u["P"] for u in system.meta["units"]]) - (E * np.conj((G + 1j * B) @ E)).real


def test_power_flow_solves_the_nodal_equations_of_a_hand_built_network():
    case = read_network_data(PPC, "ppc3")
    pf = solve_power_flow(case)
    Y = np.zeros((3, 3), complex)  # plain lines: Y = A^T diag(y) A + charging + shunts
    for f, t, r, x, b in PPC["branch"][:, :5]:
        f, t = int(f), int(t)
        y = 1 / complex(r, x)
        Y[np.ix_([f, t], [f, t])] += np.array([[y, -y], [-y, y]]) + 0.5j * b * np.eye(2)
    Y[2, 2] += 0.15j
    S = pf.V * np.conj(Y @ pf.V)
    load = (PPC["bus"][:, 2] + 1j * PPC["bus"][:, 3]) / 100
    assert abs(S[2] + load[2]) < 1e-11                          # PQ bus: injection = -load
    assert abs(S[1].real + load[1].real - 0.8) < 1e-11          # PV bus: scheduled P
    assert abs(abs(pf.V[1]) - 1.01) < 1e-15 and abs(abs(pf.V[0]) - 1.03) < 1e-15
    assert np.max(np.abs(S[[0, 1]] + load[[0, 1]] - pf.Sg)) < 1e-11


def test_pypower_import_puts_every_unit_in_balance_at_the_sep():
    case = import_network(PPC, GFM, name="ppc3")
    s = case.system()
    assert s.n == 2 and np.all(s.eigenvalues.real < 0)
    assert np.max(np.abs(np.array(s.meta["sep_angles"]) - case.coi_angles)) < 1e-8
    # P = P_g and the loads drawn at the power-flow voltage: each unit's own balance holds, not only the COI's
    assert np.max(np.abs(_unit_accelerations(s))) < 1e-9
    assert [b["id"] for b in case.doc["system"]["bus"]] == [1, 2, 3]  # 0-based PYPOWER numbers shifted to 1..


def test_written_text_reads_back_to_the_same_case(tmp_path):
    case = import_network(PPC, GFM, name="ppc3", evaluation={"window": 0.5, "slices": "all"},
                          evaluation_notes=["why: a test"])
    assert tomllib.loads(case.text) == case.doc
    assert "# why: a test" in case.text and "PD = 120 MW" in case.text and "GFM table" in case.text
    p = tmp_path / "ppc3.toml"
    p.write_text(case.text)
    X = np.random.default_rng(1).uniform(-0.5, 0.5, (10, 2))
    assert np.array_equal(certroa.load_case(p).f(X), case.system().f(X))


@pytest.mark.parametrize("bad, words", [
    ({"generator": [{"bus": 1, "H": 6.0, "X_int": 0.1}]}, "no row for the generator"),
    ({"generator": GFM["generator"] + [{"bus": 3, "H": 1.0, "X_int": 0.1}]}, "hold no in-service generator"),
    ({"D_over_M": None}, "D_over_M"),
    ({"colour": 1}, "unknown key"),
])
def test_gfm_table_errors_name_the_fix(bad, words):
    table = {k: v for k, v in {**GFM, **bad}.items() if v is not None}
    with pytest.raises(CaseError, match=words):
        import_network(PPC, table, name="ppc3")


def test_a_missing_optional_package_names_the_extra(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "matpowercaseframes", None)  # `import` then raises ImportError
    with pytest.raises(CaseError, match=r"certroa\[network\]"):
        matpowercaseframes("reading test data")


def test_matpower_file_with_a_transformer_imports_to_the_power_flow_point(tmp_path):
    pytest.importorskip("matpowercaseframes", reason="the MATPOWER reader needs the extra certroa[network]")
    case = import_network(DATA / "case3_matpower.m", DATA / "case3_gfm.csv", name="mp3", d_over_m=0.1)
    s = case.system()
    assert np.max(np.abs(np.array(s.meta["sep_angles"]) - case.coi_angles)) < 1e-8
    assert np.max(np.abs(_unit_accelerations(s))) < 1e-9
    assert any(ln.get("tap") == 1.02 for ln in case.doc["system"]["line"])
    assert "reference unit" in case.text


def test_pandapower_case9_sep_reproduces_runpp_angles():
    pn = pytest.importorskip("pandapower.networks", reason="pandapower is the extra certroa[network]")
    table = {"D_over_M": 0.1, "generator": [{"bus": 1, "H": 23.64, "X_int": 0.0608},
                                            {"bus": 2, "H": 6.4, "X_int": 0.1198},
                                            {"bus": 3, "H": 3.01, "X_int": 0.1813}]}
    s = import_network("pandapower:case9", table).system()
    expected = expected_coi_angles(pn.case9(), table)
    assert np.max(np.abs(np.array(s.meta["sep_angles"]) - expected)) < 1e-8
    assert np.all(s.eigenvalues.real < 0)


def test_power_flow_and_bus_admittance_match_pandapower_on_case39():
    pn = pytest.importorskip("pandapower.networks", reason="pandapower is the extra certroa[network]")
    import pandapower as pp

    from certroa.interop.power_flow import bus_admittance

    net = pn.case39()
    case = read_network_data(net, "case39")
    pf = solve_power_flow(case)
    pp.runpp(net, tolerance_mva=1e-10, numba=False)
    assert np.max(np.abs(np.abs(pf.V) - net.res_bus.vm_pu.to_numpy())) < 1e-9
    assert np.max(np.abs(np.angle(pf.V) - np.radians(net.res_bus.va_degree.to_numpy()))) < 1e-9
    # pandapower keeps its Ybus in the private _ppc after a run; the taps of the 12 transformers are in it
    assert np.max(np.abs(bus_admittance(case) - net._ppc["internal"]["Ybus"].toarray())) < 1e-9


def test_cli_import_writes_a_loadable_case(tmp_path):
    pytest.importorskip("matpowercaseframes", reason="the MATPOWER reader needs the extra certroa[network]")
    from certroa.cli import main

    out = tmp_path / "mp3.toml"
    args = ["import", str(DATA / "case3_matpower.m"), "--gfm", str(DATA / "case3_gfm.csv"), "--d-over-m", "0.2",
            "--window", "0.6", "--slices", "x1,x2", "--out", str(out)]
    assert main(args) == 0
    s = certroa.load_case(out)
    assert s.evaluation.window == 0.6 and s.evaluation.slices == ((0, 1),)
    assert "# Command: certroa import" in out.read_text()
    assert main(args) == 2  # refuses to overwrite without --force


def test_a_generator_on_a_pq_bus_injects_its_scheduled_p_and_q():
    ppc = {k: np.array(v, copy=True) if k != "baseMVA" else v for k, v in PPC.items()}
    ppc["bus"][1, 1] = 1  # bus 2 becomes PQ: its generator delivers PG + j QG instead of holding VG
    ppc["gen"][1, 2] = 25.0
    pf = solve_power_flow(read_network_data(ppc, "pq_gen"))
    assert abs(pf.Sg[1] - (0.8 + 0.25j)) < 1e-11
