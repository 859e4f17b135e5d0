"""`certroa report DIR [DIR ...]`: print the tables of finished runs; with several, the cross-case bar chart."""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("report", help="print the tables of a run directory (written by `certroa run`)")
    p.add_argument("dirs", nargs="+", metavar="DIR", help="run directories")
    p.add_argument("--bars", default=None, metavar="PNG",
                   help="also draw the bar chart of mean ROA size across the given runs (paper Fig. topo_4mg)")
    p.set_defaults(func=run)


def run(args) -> int:
    from certroa.pipeline import results
    from certroa.pipeline.report import format_tables

    docs = [results.read(d) for d in args.dirs]
    for doc in docs:
        print(format_tables(doc))
    if args.bars:
        from certroa.evaluation.plots import plot_case_bars
        from certroa.pipeline.report import paper_of

        values = {d["case"]: {m: e["mean_pct"] for m, e in d["methods"].items() if e["mean_pct"] is not None}
                  for d in docs}
        statuses = {d["case"]: {m: e["status"] for m, e in d["methods"].items()} for d in docs}
        paper = {d["case"]: {m: paper_of(d).value(m) for m in paper_of(d).methods} for d in docs}
        truth = {d["case"]: d["truth"]["mean_pct"] for d in docs if d.get("truth")}
        columns = {m: paper_of(d).column(m) for d in docs for m in paper_of(d).methods}
        plot_case_bars(values, args.bars, paper=paper, truth=truth or None, statuses=statuses, paper_labels=columns)
        print(f"wrote {args.bars}")
    return 0
