"""The tables of a run: `tables.md` (markdown), `tables.tex` (LaTeX, booktabs) and `tables.csv` (one tidy row per
method and slice).  `certroa report DIR` prints the markdown again from `results.json`.

Two tables:

* ROA size per slice (the paper's Table I layout for one slice, Tables III/V for several): one column per
  method and, with `--truth`, the oracle's ground truth.  The published value follows in parentheses only when
  the case file has a `[paper]` table (the paper's three cases); a user's case has no paper column.
* Every method: status, queries, sizes and wall time; with `--truth` also coverage of and false inclusion in
  the true ROA (without it those columns are left out, never printed as dashes).

Columns of the second table are a list of `Column` specs (`METHOD_COLUMNS`, `TRUTH_COLUMNS`, `TAIL_COLUMNS` with
the audit bound and the wall time): a new metric is
one line there.  The proposed method is named with the verified core it grew from.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from certroa.settings import PaperSettings

NAMES = {"lqr": "LQR (lyap, Q = I)", "quadratic": "Quadratic (optimised)", "sos": "SOS", "neural": "Neural",
         "flow": "Flow (validated integration)", "proposed": "Proposed"}
UNPROVEN = ("refuted", "inconclusive")
LQR_NOTE = ("LQR here is the Lyapunov function of the linearisation: V = x'Px with A'P + PA = -I "
            "(`control.lyap`, Q = I), at the largest level the verifier proves; not the Riccati P of `control.lqr`.")


def _f(v, nd: int = 2) -> str:
    return "—" if v is None else f"{v:.{nd}f}"


def paper_of(doc: dict) -> PaperSettings:
    """The published numbers stored in a results doc (the case file's `[paper]` table; empty when none)."""
    return PaperSettings.from_table(doc.get("paper") or {})


def method_name(doc: dict, method: str) -> str:
    """Display name; the proposed method with its core (`Proposed, grown from Neural`)."""
    name = NAMES.get(method, method)
    core = ((doc["methods"].get(method) or {}).get("summary") or {}).get("core")
    if method == "proposed" and core:
        name += f", grown from {NAMES.get(core, core)}" if core in NAMES else f", grown from {core}"
    return name


@dataclass
class Table:
    title: str
    note: str
    header: list
    rows: list


def _mean_of(m: dict, key: str, pick):
    vals = [pick(c) for c in (m.get("truth") or {}).get("slices", {}).values()]
    vals = [v for v in vals if v is not None]
    return None if not vals else (sum(vals) / len(vals) if key == "mean" else max(vals))


@dataclass(frozen=True)
class Column:
    """A column of the method table: `value(doc, name, entry)` -> number or text (None prints as a dash)."""

    head: str
    value: Callable
    digits: int = 2

    def text(self, doc, name, m) -> str:
        v = self.value(doc, name, m)
        return v if isinstance(v, str) else _f(v, self.digits)


def _wall(doc, name, m):
    return doc.get("timings", {}).get("methods", {}).get(name)


def _box(m, key):
    return ((m.get("truth") or {}).get("box") or {}).get(key)


METHOD_COLUMNS = [
    Column("status", lambda d, n, m: m["status"]),
    Column("queries", lambda d, n, m: "—" if m.get("queries") is None else str(m["queries"])),
    Column("mean ROA size (%)", lambda d, n, m: m.get("mean_pct")),
    Column("box size (%)", lambda d, n, m: m.get("box_pct")),
]
TRUTH_COLUMNS = [
    Column("coverage of truth (%)", lambda d, n, m: _mean_of(m, "mean", lambda c: c["coverage_pct"])),
    Column("worst false incl. (%)", lambda d, n, m: _mean_of(m, "max", lambda c: c["false_inclusion_pct"]), 3),
    Column("box coverage (%)", lambda d, n, m: _box(m, "coverage_pct")),
    Column("box false incl. (%)", lambda d, n, m: _box(m, "false_inclusion_pct"), 3),
]
def _audit(doc, name, m):
    aud = m.get("audit")
    if aud and "error" in aud:
        return "not made"
    if aud:
        return f"{aud['eps']:.2g} ({aud['unstable']}/{aud['samples']})"
    return "proof" if m.get("status") == "verified" else "—"


AUDIT_NOTE = ("audit eps = Clopper-Pearson upper bound on the region's unstable fraction (unstable / samples; "
              "confidence in results.json; its simulations are not queries).")
TAIL_COLUMNS = [Column("audit eps", _audit), Column("wall (s)", _wall, 1)]


def _cell(doc, paper, method, slice_name=None) -> str:
    m = doc["methods"][method]
    if m["status"] in ("failed", "skipped", "missing"):  # no region (missing: an interrupted run)
        return m["status"]
    v = m["mean_pct"] if slice_name is None else m["slices"].get(slice_name)
    p = paper.value(method, slice_name)
    # a certificate the verifier did not prove is shown, but flagged: it is not a result
    flag = "†" if m["status"] in UNPROVEN else ""
    return _f(v) + flag + ("" if p is None else f" ({p:.2f})")


def size_table(doc: dict) -> Table:
    """ROA size per slice and method (and the ground truth with `--truth`)."""
    methods, truth, paper = list(doc["methods"]), doc.get("truth"), paper_of(doc)
    slices = doc["settings"]["evaluation"]["slices"]
    w, N = doc["settings"]["evaluation"]["window"], doc["settings"]["samples"]
    title = f"ROA size (% of the slice window [-{w:g}, {w:g}]^2, Monte Carlo, {N} samples per slice)"
    notes = []
    if paper.present:
        cols = ", ".join(f"\"{paper.column(m)}\" for {NAMES.get(m, m)}" for m in paper.methods)
        notes.append(f"In parentheses: the published value (paper columns {cols}); source: {paper.source}.")
    notes.append(f"Ground truth = oracle labels on a {truth['grid']} x {truth['grid']} grid per slice." if truth
                 else "Run with `--truth` for the ground truth and each method's coverage of it.")
    head = ["Slice"] + [method_name(doc, m) + " (%)" for m in methods] + (["Ground truth (%)"] if truth else [])
    rows = [[f"({s})"] + [_cell(doc, paper, m, s) for m in methods] + ([_f(truth["slices"][s])] if truth else [])
            for s in slices]
    if len(slices) > 1:
        rows.append(["**Mean**"] + [_cell(doc, paper, m) for m in methods] + ([_f(truth["mean_pct"])] if truth else []))
    return Table(title, " ".join(notes), head, rows)


def method_table(doc: dict) -> Table:
    """Every method's status, queries, sizes, wall time; coverage and false inclusion only with the truth."""
    truth = doc.get("truth")
    cols = METHOD_COLUMNS + (TRUTH_COLUMNS if truth else []) + TAIL_COLUMNS
    note = ("box = uniform samples of the whole window hypercube. " +
            ("coverage = % of the true ROA inside the region (mean over slices); false inclusion = % of the window "
             "claimed but unstable (worst slice)." if truth else
             "Coverage of and false inclusion in the true ROA need the ground truth (`--truth`)."))
    rows = [[method_name(doc, n)] + [c.text(doc, n, m) for c in cols] for n, m in doc["methods"].items()]
    if truth:
        ref = {"status": "reference", "queries": f"{truth['grid']}² per slice", "mean ROA size (%)": truth["mean_pct"],
               "box size (%)": truth["box_pct"], "coverage of truth (%)": 100.0, "worst false incl. (%)": 0.0,
               "box coverage (%)": 100.0, "box false incl. (%)": 0.0}
        rows.append(["Ground truth (oracle)"] + [ref[c.head] if isinstance(ref.get(c.head), str) else
                                                _f(ref.get(c.head), c.digits) for c in cols])
    title = "Every method against the oracle" if truth else "Every method"
    return Table(title, note, ["Method"] + [c.head for c in cols], rows)


def _notes(doc: dict) -> list[str]:
    out = []
    if any(m["status"] in UNPROVEN for m in doc["methods"].values()):
        out.append("† the verifier did not prove this certificate (status refuted or inconclusive): its set is shown "
                   "for comparison only and is not a region of attraction.")
    for name, m in doc["methods"].items():
        if m["status"] == "skipped":
            out.append(f"{method_name(doc, name)} skipped: {m.get('error')}.")
    prop = doc["methods"].get("proposed") or {}
    core = (prop.get("summary") or {}).get("core")
    if core:
        out.append(f"The proposed region (probabilistic GP readout) grew from the verified `{core}` region, the "
                   "largest verified certificate of this run; with other `--methods` it grows from another core.")
    share = (prop.get("summary") or {}).get("proven_by_flow")
    if share:
        out.append(share["statement"][0].upper() + share["statement"][1:] + " (the rest of it is estimated, not "
                   "proven).")
    if "lqr" in doc["methods"]:
        out.append(LQR_NOTE)
    paper = paper_of(doc)
    if paper.present and paper.queries:
        out.append(f"Paper query budget for this case: {paper.queries_note or paper.queries}.")
    t = doc.get("timings", {})
    if t.get("total_s") is not None:
        stages = ", ".join(f"{k} {v:.1f} s" for k, v in t.get("stages", {}).items())
        out.append(f"Wall time {t['total_s']:.1f} s ({stages}; methods as listed).")
    return out


def _heading(doc: dict) -> str:
    smoke = " — SMOKE RUN (shrunk budgets; not for reporting)" if doc.get("smoke") else ""
    return f"{doc['case']} (n = {doc['n']}), seed {doc['seed']}{smoke}"


def _md(t: Table) -> list[str]:
    return [f"### {t.title}", "", t.note, "", "| " + " | ".join(t.header) + " |", "|" + "---|" * len(t.header),
            *["| " + " | ".join(r) + " |" for r in t.rows], ""]


def format_tables(doc: dict) -> str:
    """Markdown tables of a results doc."""
    lines = [f"## {_heading(doc)}", ""] + _md(size_table(doc)) + _md(method_table(doc)) + _notes(doc)
    return "\n".join(lines).rstrip() + "\n"


_TEX = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "#": r"\#", "_": r"\_", "$": r"\$", "{": r"\{",
        "}": r"\}", "~": r"$\sim$", "^": r"\^{}", "†": r"$^\dagger$", "²": r"$^2$", "—": "--", "`": ""}


def _tex(s: str) -> str:
    s = str(s).replace("**", "")
    return "".join(_TEX.get(ch, ch) for ch in s)


def format_latex(doc: dict) -> str:
    """The two tables as LaTeX `table` environments (booktabs), with the notes as a caption."""
    out = [f"% certroa tables: {_heading(doc)}", "% \\usepackage{booktabs}", ""]
    for t in (size_table(doc), method_table(doc)):
        caption = f"{_tex(doc['case'])}: {_tex(t.title)}. {_tex(t.note)}"
        out += ["\\begin{table}[t]", "\\centering", f"\\caption{{{caption}}}",
                "\\begin{tabular}{l" + "c" * (len(t.header) - 1) + "}", "\\toprule",
                " & ".join(_tex(h) for h in t.header) + " \\\\", "\\midrule",
                *[" & ".join(_tex(c) for c in r) + " \\\\" for r in t.rows], "\\bottomrule", "\\end{tabular}",
                "\\end{table}", ""]
    out += [f"% {_tex(n)}" for n in _notes(doc)]
    return "\n".join(out) + "\n"


CSV_FIELDS = ("case", "n", "seed", "smoke", "method", "status", "core", "slice", "roa_size_pct", "stderr_pct",
              "paper_pct", "truth_pct", "coverage_pct", "false_inclusion_pct", "queries")


def tidy_rows(doc: dict) -> list[dict]:
    """One row per method and slice, plus a `mean` and a `box` row per method (numbers, not text)."""
    paper, truth, rows = paper_of(doc), doc.get("truth") or {}, []
    for name, m in doc["methods"].items():
        base = {"case": doc["case"], "n": doc["n"], "seed": doc["seed"], "smoke": bool(doc.get("smoke")),
                "method": name, "status": m["status"], "core": (m.get("summary") or {}).get("core"),
                "queries": m.get("queries")}
        tr = (m.get("truth") or {}).get("slices", {})
        for s in doc["settings"]["evaluation"]["slices"]:
            c = tr.get(s) or {}
            rows.append({**base, "slice": s, "roa_size_pct": (m.get("slices") or {}).get(s),
                         "stderr_pct": (m.get("slices_stderr") or {}).get(s), "paper_pct": paper.value(name, s),
                         "truth_pct": (truth.get("slices") or {}).get(s), "coverage_pct": c.get("coverage_pct"),
                         "false_inclusion_pct": c.get("false_inclusion_pct")})
        rows.append({**base, "slice": "mean", "roa_size_pct": m.get("mean_pct"), "paper_pct": paper.value(name),
                     "truth_pct": truth.get("mean_pct"),
                     "coverage_pct": _mean_of(m, "mean", lambda c: c["coverage_pct"]),
                     "false_inclusion_pct": _mean_of(m, "max", lambda c: c["false_inclusion_pct"])})
        rows.append({**base, "slice": "box", "roa_size_pct": m.get("box_pct"), "stderr_pct": m.get("box_stderr"),
                     "truth_pct": truth.get("box_pct"), "coverage_pct": _box(m, "coverage_pct"),
                     "false_inclusion_pct": _box(m, "false_inclusion_pct")})
    return rows


def format_csv(doc: dict) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    w.writeheader()
    for r in tidy_rows(doc):
        w.writerow({k: "" if r.get(k) is None else r[k] for k in CSV_FIELDS})
    return buf.getvalue()


def write_tables(doc: dict, path) -> Path:
    """Write `path` (markdown) and, next to it, the same tables as `.tex` and `.csv`; returns `path`."""
    path = Path(path)
    path.write_text(format_tables(doc))
    path.with_suffix(".tex").write_text(format_latex(doc))
    path.with_suffix(".csv").write_text(format_csv(doc))
    return path
