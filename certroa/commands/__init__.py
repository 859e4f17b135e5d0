"""CLI sub-commands, one module each (listed in `certroa.cli.COMMANDS`); `add_command` gives every one the same
help layout: a one-line summary, a paragraph of description and worked examples."""

from __future__ import annotations

import argparse


def add_command(sub, name: str, summary: str, description: str, examples: list[tuple[str, str]]):
    """An argparse sub-parser `name` whose `--help` shows `description` and the `examples` (`(command, what)`)."""
    lines = ["examples:"]
    for command, what in examples:
        lines += [f"  # {what}", f"  {command}", ""]
    return sub.add_parser(name, help=summary, description=description, epilog="\n".join(lines).rstrip(),
                          formatter_class=argparse.RawDescriptionHelpFormatter)


def case_of_region(region_path) -> str | None:
    """The case recorded in `results.json` of the run directory above `regions/` (None if there is none)."""
    import json
    from pathlib import Path

    region_path = Path(region_path)
    for d in (region_path.parent.parent, region_path.parent):
        f = d / "results.json"
        if f.exists():
            try:
                return json.loads(f.read_text()).get("case")
            except json.JSONDecodeError:
                return None
    return None
