"""`tables.md` of a run: the paper's tables (Table I layout for one slice, Tables III/V per slice) with a
ground-truth column, and every method against the oracle's truth.  `certroa report DIR` prints them."""

from __future__ import annotations

from pathlib import Path

from certroa.evaluation.paper import PAPER_QUERIES, paper_value

NAMES = {"lqr": "LQR", "quadratic": "Quadratic (opt.)", "sos": "SOS", "neural": "Neural (Lipschitz)",
         "proposed": "Proposed"}


def _f(v, nd: int = 2) -> str:
    return "—" if v is None else f"{v:.{nd}f}"


def _cell(doc, method, slice_name=None) -> str:
    m = doc["methods"][method]
    if m["status"] == "failed":
        return m["status"]
    v = m["mean_pct"] if slice_name is None else m["slices"].get(slice_name)
    p = paper_value(doc["case"], method, slice_name)
    # a certificate the verifier did not prove is shown, but flagged: it is not a result
    flag = "" if m["status"] in ("verified", "estimated") else "†"
    return _f(v) + flag + ("" if p is None else f" ({p:.2f})")


def _size_table(doc) -> list[str]:
    methods = list(doc["methods"])
    truth = doc.get("truth")
    slices = doc["settings"]["evaluation"]["slices"]
    w, N = doc["settings"]["evaluation"]["window"], doc["settings"]["samples"]
    lines = [f"### ROA size (% of the slice window [-{w:g}, {w:g}]^2, Monte Carlo, {N} samples per slice)", "",
             "certroa's value, the paper's published value in parentheses; ground truth = oracle labels on a "
             f"{truth['grid']} x {truth['grid']} grid." if truth else
             "certroa's value, the paper's published value in parentheses (run with `--truth` for the ground truth).",
             ""]
    if len(slices) == 1:  # Table I layout: one row per method
        lines += ["| Method | ROA size (%) | Status |", "|---|---|---|"]
        for m in methods:
            lines.append(f"| {NAMES.get(m, m)} | {_cell(doc, m, slices[0])} | {doc['methods'][m]['status']} |")
        if truth:
            lines.append(f"| **Ground truth (oracle)** | {_f(truth['slices'][slices[0]])} | reference |")
        return lines
    head = "| Slice | " + " | ".join(NAMES.get(m, m) + " (%)" for m in methods) + (" | Ground truth (%) |" if truth
                                                                                     else " |")
    lines += [head, "|" + "---|" * (len(methods) + 1 + bool(truth))]
    for s in slices:
        row = f"| ({s}) | " + " | ".join(_cell(doc, m, s) for m in methods)
        lines.append(row + (f" | {_f(truth['slices'][s])} |" if truth else " |"))
    row = "| **Mean** | " + " | ".join(_cell(doc, m) for m in methods)
    lines.append(row + (f" | {_f(truth['mean_pct'])} |" if truth else " |"))
    return lines


def _truth_table(doc) -> list[str]:
    truth = doc.get("truth")
    lines = ["### Every method against the oracle", "",
             "coverage = % of the true ROA inside the region (mean over slices); false inclusion = % of the window "
             "claimed but unstable (worst slice); box = uniform samples of the whole window hypercube.", "",
             "| Method | status | queries | mean ROA size (%) | box size (%) | coverage of truth (%) | "
             "worst false incl. (%) | box coverage (%) | box false incl. (%) | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, m in doc["methods"].items():
        wall = doc.get("timings", {}).get("methods", {}).get(name)
        q = m.get("queries")
        if m["status"] == "failed":
            lines.append(f"| {NAMES.get(name, name)} | {m['status']} | — | — | — | — | — | — | — | {_f(wall, 1)} |")
            continue
        cov = fi = bcov = bfi = None
        if m.get("truth"):
            sl = m["truth"]["slices"]
            covs = [c["coverage_pct"] for c in sl.values() if c["coverage_pct"] is not None]
            cov = sum(covs) / len(covs) if covs else None
            fi = max((c["false_inclusion_pct"] for c in sl.values()), default=None)
            if m["truth"].get("box"):
                bcov, bfi = m["truth"]["box"]["coverage_pct"], m["truth"]["box"]["false_inclusion_pct"]
        lines.append(f"| {NAMES.get(name, name)} | {m['status']} | {'—' if q is None else q} | {_f(m['mean_pct'])} | "
                     f"{_f(m['box_pct'])} | {_f(cov)} | {_f(fi, 3)} | {_f(bcov)} | {_f(bfi, 3)} | {_f(wall, 1)} |")
    if truth:
        lines.append(f"| Ground truth (oracle) | reference | {truth['grid']}² per slice | {_f(truth['mean_pct'])} | "
                     f"{_f(truth['box_pct'])} | 100 | 0 | 100 | 0 | — |")
    return lines


def format_tables(doc: dict) -> str:
    """Markdown tables of a results doc."""
    head = [f"## {doc['case']} (n = {doc['n']}), seed {doc['seed']}" + (" — SMOKE RUN (shrunk budgets; not for "
                                                                         "reporting)" if doc.get("smoke") else ""), ""]
    q = PAPER_QUERIES.get(doc["case"])
    tail = [""]
    if any(m["status"] in ("refuted", "inconclusive") for m in doc["methods"].values()):
        tail.append("† the verifier did not prove this certificate (status refuted or inconclusive): its set is shown "
                    "for comparison only and is not a region of attraction.")
    tail.append(f"Paper query budget for this case: {q}." if q else "")
    t = doc.get("timings", {})
    if t.get("total_s") is not None:
        stages = ", ".join(f"{k} {v:.1f} s" for k, v in t.get("stages", {}).items())
        tail.append(f"Wall time {t['total_s']:.1f} s ({stages}; methods as listed).")
    return "\n".join(head + _size_table(doc) + [""] + _truth_table(doc) + tail).rstrip() + "\n"


def write_tables(doc: dict, path) -> Path:
    path = Path(path)
    path.write_text(format_tables(doc))
    return path
