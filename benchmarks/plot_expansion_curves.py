"""Coverage of the true ROA against oracle queries, on the slices and in the whole window box (issue 15).

    python benchmarks/plot_expansion_curves.py benchmarks/results/expansion_case1_*_s*.json --out \
        benchmarks/results/expansion_coverage_case1.png

Reads the `curve` of each `benchmarks/expansion.py` result (one line per file: preset and seed in the legend) and
draws two panels: mean slice coverage and box coverage against the queries spent.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from matplotlib.figure import Figure


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    fig = Figure(figsize=(9, 3.6), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for f in args.files:
        doc = json.loads(Path(f).read_text())
        q = [c["queries"] for c in doc["curve"]]
        label = f"{doc['case']} {doc['preset']} seed {doc['settings']['seed']}"
        style = "-" if doc["preset"] == "default" else "--"
        axes[0].plot(q, [c["slice_coverage"] for c in doc["curve"]], style, marker=".", label=label)
        axes[1].plot(q, [c["box_coverage"] for c in doc["curve"]], style, marker=".", label=label)
    for ax, title in zip(axes, ("mean over the slices", "whole window box"), strict=True):
        ax.set_title(f"coverage of the true ROA: {title}")
        ax.set_xlabel("oracle queries")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("coverage |R ∩ T| / |T|")
    axes[0].set_ylim(0, 1.02)
    axes[1].legend(fontsize=7, loc="lower right")
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
