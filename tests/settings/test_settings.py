"""Stage settings: one `from_table` for every table (unknown keys, types, ranges, every mistake at once), the case
file built into `System.settings` when loaded, and `certroa validate` / `certroa run` on a file with mistakes."""

from dataclasses import fields
from pathlib import Path

import pytest
import tomllib

import certroa
from certroa.cli import main
from certroa.errors import CaseError, ConfigError
from certroa.settings import (
    CaseSettings,
    CertificateSettings,
    ExpansionSettings,
    FlowSettings,
    NeuralSettings,
    OracleSettings,
    PipelineSettings,
    VerifierSettings,
)

BAD = Path(__file__).with_name("bad_case.toml")
STAGES = [ExpansionSettings, NeuralSettings, OracleSettings, CertificateSettings, PipelineSettings, VerifierSettings,
          FlowSettings]


@pytest.mark.parametrize("cls", STAGES, ids=lambda c: c.__name__)
def test_defaults_round_trip_through_a_table(cls):
    st = cls()
    assert cls.from_table(st.to_dict()) == st  # tuples come back from TOML arrays (lists)
    assert cls.from_table(None) == st


def test_every_mistake_of_a_table_is_reported():
    with pytest.raises(ConfigError) as info:
        ExpansionSettings.from_table({"gamma": 1.5, "batch": "5", "colour": 1, "lengthscale_bounds": [0.1]})
    problems = info.value.problems
    assert len(problems) == 4
    assert any("gamma = 1.5: must be < 1" in p for p in problems)
    assert any("batch = '5': must be an integer" in p for p in problems)
    assert any("unknown key(s) ['colour']" in p for p in problems)
    assert any("lengthscale_bounds" in p and "2 entries" in p for p in problems)


def test_types_choices_and_relations():
    assert ExpansionSettings.from_table({"alpha": 1}).alpha == 1.0 and isinstance(ExpansionSettings(alpha=1).alpha,
                                                                                    float)
    with pytest.raises(ConfigError, match="must be a number"):
        OracleSettings(rho_max=True)  # a bool is not a number
    with pytest.raises(ConfigError, match="one of"):
        NeuralSettings(exclusion="nearby")
    with pytest.raises(ConfigError, match="eps_s < rho_max"):
        OracleSettings(eps_s=6.0)
    with pytest.raises(ConfigError, match="far_scale"):
        ExpansionSettings(far_scale=0.5)
    assert OracleSettings.from_table({"t_max": 10}).t_max == 10.0  # `float | None`
    assert PipelineSettings.from_table({"methods": "lqr, neural"}).methods == ("lqr", "neural")


def test_collecting_instead_of_raising():
    problems = []
    st = NeuralSettings.from_table({"R": -1, "steps": -3}, problems=problems)
    assert st == NeuralSettings() and len(problems) == 2


def test_override_is_checked():
    st = CertificateSettings()
    assert st.override(rel_tol=0.1, seed=None).rel_tol == 0.1
    with pytest.raises(ConfigError, match="unknown"):
        st.override(max_seconds=3)  # budgets are cells, never seconds
    with pytest.raises(ConfigError, match="rel_tol"):
        st.override(rel_tol=0.0)


def test_case_tables_are_built_when_the_case_is_loaded():
    system = certroa.load_case("case3")
    doc = tomllib.loads((Path(certroa.__file__).parent / "cases" / "case3.toml").read_text())
    assert isinstance(system.settings, CaseSettings) and system.settings.evaluation is system.evaluation
    for table in ("certificate", "neural", "expansion"):
        built = getattr(system.settings, table)
        for key, value in doc[table].items():
            assert built.to_dict()[key] == value, (table, key)
    assert CertificateSettings.from_system(system, seed=3).rel_tol == doc["certificate"]["rel_tol"]
    assert {f.name for f in fields(CaseSettings)} == set(CaseSettings.tables())


def test_one_home_for_the_budget(tmp_path):
    case = tmp_path / "c.toml"
    case.write_text('[system]\nkind = "smib"\nM = 1\nD = 0.1\nPm = 1\nPmax = 2\n[pipeline]\nbudget = 40\n')
    with pytest.raises(CaseError, match=r"\[expansion\] budget"):
        certroa.load_case(case)


def test_a_case_with_one_mistake_per_table_is_reported_in_one_go():
    with pytest.raises(CaseError) as info:
        certroa.load_case(BAD)
    problems = info.value.problems
    tables = ("evaluation", "oracle", "certificate", "neural", "expansion", "flow", "pipeline")
    assert len(problems) == len(tables)
    for table, problem in zip(tables, problems, strict=True):
        assert problem.startswith(f"[{table}]"), problem


def test_validate_lists_every_mistake(capsys):
    assert main(["validate", str(BAD)]) == 2
    err = capsys.readouterr().err
    for words in ("window = -0.8", "'jax'", "max_cells = 0", "'sixteen'", "budgett", "off_plane = 0.0", "magic"):
        assert words in err
    assert main(["validate", "case1"]) == 0
    assert "valid" in capsys.readouterr().out


def test_run_refuses_a_bad_case_before_any_stage(tmp_path, capsys, monkeypatch):
    import certroa.pipeline

    def must_not_run(*args, **kwargs):
        raise AssertionError("the pipeline started")

    monkeypatch.setattr(certroa.pipeline, "run_pipeline", must_not_run)
    out = tmp_path / "run"
    assert main(["run", str(BAD), "--out", str(out), "--quiet"]) == 2
    assert not out.exists()
    err = capsys.readouterr().err
    assert "7 mistakes" in err and "Traceback" not in err


def test_info_reports_the_mistakes_too(capsys):
    assert main(["info", str(BAD)]) == 2
    assert "7 mistakes" in capsys.readouterr().err



def test_flow_settings_collect_mistakes_and_resolve_by_dimension():
    with pytest.raises(ConfigError) as info:
        FlowSettings.from_table({"order": 0, "off_plane": 0.0, "split_rule": "random", "grid_size": 4})
    problems = info.value.problems
    assert len(problems) == 4 and any("grid_size" in p for p in problems)
    with pytest.raises(ConfigError, match="degree 2 needs order >= 2"):
        FlowSettings(order=1, degree=2)
    assert FlowSettings(order=1).degree == 1 and FlowSettings().degree == 2
    from certroa.settings.flow import DEFAULTS_BY_DIMENSION

    two, six = certroa.load_case("case1"), certroa.load_case("case3")
    a, b = FlowSettings().resolve(two), FlowSettings().resolve(six)
    keys = ("grid", "max_depth", "max_boxes")
    assert a.resolved and {k: getattr(a, k) for k in keys} == DEFAULTS_BY_DIMENSION[1]
    assert {k: getattr(b, k) for k in keys} == DEFAULTS_BY_DIMENSION[5]
    assert FlowSettings(grid=3).resolve(six).grid == 3
    from certroa.systems import generic

    big = FlowSettings().resolve(generic(lambda x: -x, 18, name="n18"))  # a 10-unit network's dimension
    assert {k: getattr(big, k) for k in keys} == DEFAULTS_BY_DIMENSION[10]
    assert big.max_boxes < b.max_boxes <= a.max_boxes  # the box budget never grows with n (a box-step costs more)
    assert a.width_limit == 0.625 * two.evaluation.window  # scale-free: from the window, not from the case
    assert FlowSettings(max_boxes=7).resolve(six).max_boxes == 7
