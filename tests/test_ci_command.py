"""The README's test command and `.ci/run` are one command (CI must run what the README tells a user to run)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _readme_command() -> str:
    for line in (ROOT / "README.md").read_text().splitlines():
        if line.rstrip().endswith("# the test command (CI runs it)"):
            return line.split("#")[0].strip()
    raise AssertionError("README.md has no line ending in '# the test command (CI runs it)'")


def test_ci_runs_the_readme_test_command():
    ci = [ln.strip() for ln in (ROOT / ".ci" / "run").read_text().splitlines() if ln.strip() and ln[0] != "#"]
    readme = _readme_command()
    assert ci[-1] == "python -m " + readme, (ci[-1], readme)


def test_the_test_command_runs_the_slow_checks_and_the_notebooks():
    readme = _readme_command()
    assert '-m "not slow" tests' in readme and "-m slow --nbmake tests notebooks" in readme
