"""Figure: coverage of the true ROA (mean over the slices run) against the number of boxes integrated, one line per
benchmark JSON written by `benchmarks/flow.py` (its per-round history).

    python benchmarks/flow_figure.py /tmp/flow_case1.json /tmp/flow_case2.json ... \
        --out benchmarks/results/flow_coverage.png
"""

from __future__ import annotations

import argparse
import json

import matplotlib

matplotlib.use("Agg")
from matplotlib.figure import Figure  # noqa: E402  (object API, no pyplot state)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="+")
    ap.add_argument("--out", default="benchmarks/results/flow_coverage.png")
    args = ap.parse_args()
    fig = Figure(figsize=(6.4, 4.2), dpi=130)
    ax = fig.add_subplot(1, 1, 1)
    for path in args.files:
        doc = json.load(open(path))
        hist = doc["history"]
        boxes = [0] + [h["integrated"] for h in hist]
        cov = [doc["mean_K_coverage_pct"]] + [h["coverage_pct"] for h in hist]
        label = f"{doc['case']} ({doc['K'].split('/')[-1]}{' ' + doc['tag'] if doc.get('tag') else ''})"
        ax.plot(boxes, cov, marker="o", ms=3, label=label)
    ax.set_xscale("symlog", linthresh=100)
    ax.set_xlabel("boxes integrated")
    ax.set_ylabel("verified / true ROA, mean over slices (%)")
    ax.set_ylim(0, 100)
    ax.axhline(90, color="0.6", lw=0.8, ls="--")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.out)
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
