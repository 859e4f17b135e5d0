"""The `[paper]` table: published numbers come from the case file (checked like every table), not from a name."""

import pytest

import certroa
from certroa.errors import CaseError, ConfigError
from certroa.settings import PaperSettings
from certroa.systems.case_file import from_dict

SMIB = {"kind": "smib", "M": 1.0, "D": 0.1, "Pm": 2.0, "Pmax": 2.5}


def test_the_paper_cases_carry_their_tables():
    p = certroa.load_case("case3").settings.paper
    assert p.present and len(p.slices) == 15 and p.value("neural", "x4,x5") == 13.96 and p.value("proposed") == 17.8
    assert p.column("neural") == "Lipschitz" and p.value("quadratic") is None and "Table V" in p.source
    assert certroa.load_case("case1").settings.paper.queries == 50
    assert not certroa.load_case("ieee39").settings.paper.present


def test_a_case_named_like_a_paper_case_gets_no_paper_values():
    system = from_dict({"name": "case1", "system": SMIB})
    assert not system.settings.paper.present and system.settings.paper.value("lqr") is None


def test_every_mistake_of_a_paper_table_is_reported():
    table = {"source": "", "methods": ["lqr", "magic"], "columns": ["LQR"], "slices": ["x1,x2", "x1,x9"],
             "values": [[1.0, 2.0]], "mean": [1.0, 2.0]}
    with pytest.raises(ConfigError) as e:
        PaperSettings.from_table(table, n=2)
    text = "\n".join(e.value.problems)
    for what in ("x1,x9", "source must say", "not certroa methods", "columns must name", "one row per slice"):
        assert what in text
    with pytest.raises(CaseError, match="paper"):
        from_dict({"system": SMIB, "paper": {"mean": [120.0], "methods": ["lqr"], "columns": ["LQR"],
                                              "source": "x"}})
