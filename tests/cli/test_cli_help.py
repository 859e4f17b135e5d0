"""What a reader of the command line sees: every sub-command explains itself with examples, defaults are printed
from the settings in force for a case, `cases` lists the shipped cases, `init` writes a file that loads."""

import pytest

from certroa.cli import COMMANDS, build_parser, main
from certroa.systems import load_case
from certroa.systems.case_file import builtin_cases

NAMES = [c for c in build_parser()._subparsers._group_actions[0].choices]


def help_of(capsys, *argv) -> str:
    assert main([*argv, "--help"]) == 0  # `main` turns argparse's exit into the return code
    return capsys.readouterr().out


def test_top_level_help_is_for_users(capsys):
    text = help_of(capsys)
    assert "certroa/commands" not in text and "one module" not in text and "sub-command per" not in text
    assert "region" in text.lower() and "a first session:" in text
    assert len(NAMES) == len(COMMANDS)
    for name in NAMES:
        assert f"    {name}" in text


@pytest.mark.parametrize("name", NAMES)
def test_every_subcommand_has_a_description_and_two_examples(capsys, name):
    text = help_of(capsys, name)
    head, _, examples = text.partition("examples:")
    assert examples, f"{name} --help shows no examples"
    commands = [ln.strip() for ln in examples.splitlines() if ln.strip().startswith("certroa ")]
    assert len(commands) >= 2 and all(c.split()[1] == name for c in commands)
    description = head.split("\n\n")[1]  # usage, then the paragraph
    assert len(description.split()) >= 25, f"{name}: the description is not a paragraph"


def test_cases_lists_every_shipped_case(capsys):
    assert main(["cases"]) == 0
    out = capsys.readouterr().out
    for name in builtin_cases():
        line = next(ln for ln in out.splitlines() if ln.startswith(name + " "))
        assert str(load_case(name).n) in line.split()
    assert "Single GFM against an infinite bus" in out


@pytest.mark.parametrize("kind", ["smib", "network", "generic"])
def test_init_writes_a_commented_template_that_validates(tmp_path, capsys, kind):
    out = tmp_path / f"my_{kind}.toml"
    assert main(["init", f"my_{kind}", "--kind", kind, "--out", str(out)]) == 0
    text = out.read_text()
    assert sum(ln.lstrip().startswith("#") or " # " in ln for ln in text.splitlines()) >= 10  # commented
    assert main(["validate", str(out)]) == 0
    assert "valid" in capsys.readouterr().out
    assert load_case(out).name == f"my_{kind}"
    assert main(["init", f"my_{kind}", "--out", str(out)]) == 2  # no silent overwrite


def test_settings_in_force_are_printed_for_the_case(capsys):
    assert main(["info", "case1", "--settings"]) == 0
    out = capsys.readouterr().out
    assert "budget = 50" in out and "# default 220" in out  # case1's budget, not the class default
    assert main(["run", "case1", "--show-settings", "--budget", "7", "--smoke"]) == 0
    out = capsys.readouterr().out
    assert "budget = 7" in out and "smoke = true" in out
    assert "220" not in help_of(capsys, "run")  # no help text claims a default that a case file overrides


def test_no_figures_does_not_claim_figures(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "case1", "--smoke", "--methods", "lqr", "--no-figures", "--quiet", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "/figures/" not in text.splitlines()[-1] and "tables.csv" in text.splitlines()[-1]
    assert not (out / "figures").exists()
    assert (out / "tables.csv").exists() and (out / "tables.tex").read_text().count("\\begin{table}") == 2
