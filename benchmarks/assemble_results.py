"""Assemble `benchmarks/RESULTS.md` from the stage write-ups in `benchmarks/results/`.

    python benchmarks/assemble_results.py

`results/summary.md` comes first, then one section per stage (oracle, quadratic, neural, expansion, pipeline,
network), each file's top-level heading demoted one level.  Edit the files in `results/`, never RESULTS.md by hand.
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).parent
STAGES = ("oracle", "quadratic", "neural", "expansion", "pipeline", "network")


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
    parts += [demote((HERE / "results" / f"{s}.md").read_text()).rstrip() for s in STAGES]
    (HERE / "RESULTS.md").write_text("\n\n\n".join(parts) + "\n")
    print(f"wrote {HERE / 'RESULTS.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
