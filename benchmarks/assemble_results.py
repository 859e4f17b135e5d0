"""Assemble `benchmarks/RESULTS.md` from the stage write-ups in `benchmarks/results/`.

    python benchmarks/assemble_results.py

`results/summary.md` comes first, then one section per stage in the order of `STAGES`, then every other
`results/*.md` in name order (a new stage's write-up is never left out), each file's top-level heading demoted
one level.  Edit the files in `results/`, never RESULTS.md by hand.
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).parent
STAGES = ("oracle", "quadratic", "neural", "sos", "flow", "expansion", "pipeline", "network", "andes")


def demote(text: str) -> str:
    """Every markdown heading one level deeper (`# A` -> `## A`), code blocks left alone."""
    out, code = [], False
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            code = not code
        out.append("#" + line if (not code and line.startswith("#")) else line)
    return "\n".join(out)


def main() -> int:
    parts = [(HERE / "results" / "summary.md").read_text().rstrip()]
    found = {p.stem: p for p in (HERE / "results").glob("*.md") if p.stem != "summary"}
    order = [s for s in STAGES if s in found] + sorted(set(found) - set(STAGES))
    parts += [demote(found[s].read_text()).rstrip() for s in order]
    (HERE / "RESULTS.md").write_text("\n\n\n".join(parts) + "\n")
    print(f"wrote {HERE / 'RESULTS.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
