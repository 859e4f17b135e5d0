"""`certroa report DIR [DIR ...]`: print the tables of finished runs; with several, the cross-case bar chart."""

from __future__ import annotations


def register(sub) -> None:
    from certroa.commands import add_command

    p = add_command(
        sub, "report", "print the tables of finished runs; the cross-case bar chart",
        "Print the tables of one or more run directories again from their results.json (ROA size per slice, "
        "every method's status, sizes and, with the ground truth, coverage and false inclusion). With several "
        "runs, --bars draws the mean ROA size of every method across them (paper Fig. topo_4mg); --figures "
        "redraws a run's figures from its files.",
        [("certroa report runs/case1", "the tables of one run"),
         ("certroa report runs/case1 runs/case2 runs/case3 --bars bars.png", "the bar chart across the cases")])
    p.add_argument("dirs", nargs="+", metavar="DIR", help="run directories")
    p.add_argument("--bars", default=None, metavar="PNG",
                   help="also draw the bar chart of mean ROA size across the given runs (paper Fig. topo_4mg)")
    p.add_argument("--figures", default=None, metavar="DIR",
                   help="also redraw the figures of the (first) run into DIR (oracle calls for the trajectories)")
    p.add_argument("--case", default=None, help="case file of the run for --figures (default: the case named in "
                   "results.json, which must be a shipped case)")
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
    if args.figures:
        from pathlib import Path

        from certroa.evaluation.plots import save
        from certroa.pipeline.figures import figures_from_run
        from certroa.systems import load_case

        system = load_case(args.case) if args.case else None
        for name, fig in figures_from_run(args.dirs[0], system=system).items():
            print(f"wrote {save(fig, Path(args.figures) / f'{name}.png')}")
    return 0
