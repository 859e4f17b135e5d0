"""Mutation gate on the proof path (issue #20): mutate each proof module, run its fast tests, list the survivors.

    nice -n 10 python benchmarks/mutation/run.py [--modules interval,cell_test] [--label after] [--max-children 1]
    python benchmarks/mutation/run.py --baseline main --label before   # the same, with tests/ as on main
    python benchmarks/mutation/run.py --baseline a83534e --label before --killed-of after   # before, cheaply
    python benchmarks/mutation/run.py --report                         # rewrite survivors.md from results/
    ... --survivors-of after --only-unjustified [--names M1,M2]        # re-run the survivors without a reason

`modules.toml` (beside this file) lists the modules whose errors would make a proof unsound, each with the test
files that should kill its mutants (the whole suite takes minutes, far too long per mutant); a new proof module
joins by a new entry.  Per module the script copies `certroa/`, `tests/` (from the work tree, or from the git
revision `--baseline`) and `pyproject.toml` into a scratch folder, writes a `setup.cfg` `[mutmut]` section naming
that one module and its tests, runs `mutmut run` there and stores every mutant's status and diff in
`results/<label>/<module>.json`.  `--report` turns `results/before` and `results/after` into `survivors.md`:
counts per module before and after, and every remaining survivor with its one-line reason from `reasons.toml`
(patterns for equivalent mutants, e.g. a changed `np.errstate` argument, and reasons for single mutants); a
survivor without a reason is listed as "needs a test".

`--killed-of after` (for a `before` run made after the `after` run): the tests only grew from the baseline to
the work tree (check `git diff BASELINE -- tests` removes no test), so a mutant that survived the after tests
survived the before tests too, and a function no after test reached was reached by no before test.  Such a run
checks only the mutants killed under `results/after/`; the ones that survived there are stored as `survived`
and the ones with no tests as `no tests`, both listed under `inferred` (not run), and every other status there
(timeout, not checked, segfault, ...) as `not checked`, so `--report` never counts an unrun mutant as killed.

Why mutmut 3 (and not cosmic-ray 8): mutmut 3 compiles every mutant of a module into one copy of the code behind
per-function trampolines, records which tests reach each function, and runs only those tests, forked from a
process that already imported numpy, torch and casadi (about 5 s per import here); cosmic-ray rewrites the file
on disk and starts the test command afresh per mutant, so each of the ~800 mutants of interval.py would pay the
imports and the whole test subset.  mutmut works with this flat layout (`certroa/` at the root) and Python 3.11;
its scratch folder is named `mutmut_work`, since `mutants` is a test helper module here
(tests/certificates/mutants.py).  The tool is the optional extra `mutation` (`pip install -e ".[mutation]"`),
not part of the default CI install: a run takes minutes to hours, and is a hand-run check.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import tomllib

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RESULTS = HERE / "results"
WORK = "mutmut_work"


def load_modules() -> list[dict]:
    """The entries of modules.toml: `name`, `path`, `tests` (list), optional `note`."""
    doc = tomllib.loads((HERE / "modules.toml").read_text())
    return doc["module"]


def _copy_tests(dest: Path, baseline: str | None) -> None:
    if baseline is None:
        shutil.copytree(ROOT / "tests", dest / "tests", ignore=shutil.ignore_patterns("__pycache__", ".hypothesis"))
        return
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", baseline, "tests"], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(tar)) as t:
        t.extractall(dest, filter="data")


def _setup_cfg(module: dict) -> str:
    lines = ["[mutmut]", "source_paths=certroa", f"only_mutate={module['path']}", f"mutants_dir={WORK}",
             "pytest_add_cli_args_test_selection="]
    lines += [f"    {t}" for t in module["tests"]]
    lines += ["pytest_add_cli_args=", "    -p", "    no:cacheprovider", "    -x", "    -q"]
    lines += [f"    {a}" for a in module.get("args", [])]
    return "\n".join(lines) + "\n"


def _statuses(scratch: Path, env: dict) -> dict[str, str]:
    out = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=scratch, env=env,
                         capture_output=True, text=True).stdout
    found = {}
    for line in out.splitlines():
        m = re.match(r"\s*(\S+__mutmut_\d+): (.+)$", line)
        if m:
            found[m.group(1)] = m.group(2).strip()
    return found


def _diff(scratch: Path, env: dict, name: str) -> str:
    out = subprocess.run([sys.executable, "-m", "mutmut", "show", name], cwd=scratch, env=env, capture_output=True,
                         text=True).stdout
    keep = ("- ", "+ ", "-def ", "+def ")  # a top-level `def` line (mutated default arguments) has no indent
    return "\n".join(x for x in out.splitlines() if x.startswith(keep)).strip()


def run_module(module: dict, label: str, baseline: str | None, max_children: int, timeout: float,
               names: list[str] | None = None) -> dict:
    """Mutate one module and store `results/<label>/<name>.json`; returns the stored dict."""
    scratch = Path(tempfile.mkdtemp(prefix=f"mut_{module['name']}_"))
    try:
        shutil.copytree(ROOT / "certroa", scratch / "certroa", ignore=shutil.ignore_patterns("__pycache__"))
        shutil.copy(ROOT / "pyproject.toml", scratch / "pyproject.toml")
        _copy_tests(scratch, baseline)
        present = [t for t in module["tests"] if (scratch / t.split("::")[0]).exists()]  # a baseline may lack some
        (scratch / "setup.cfg").write_text(_setup_cfg({**module, "tests": present}))
        env = {**os.environ, "CERTROA_SMOKE": "1", "MPLBACKEND": "Agg", "PYTHONPATH": ""}
        t0 = time.time()
        cmd = [sys.executable, "-m", "mutmut", "run", "--max-children", str(max_children), *(names or [])]
        try:
            subprocess.run(cmd, cwd=scratch, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           timeout=timeout)
            finished = True
        except subprocess.TimeoutExpired:
            finished = False
        status = _statuses(scratch, env)
        n_mutants = len(status)
        if names:
            status = {k: v for k, v in status.items() if k in set(names)}
        survivors = {k: _diff(scratch, env, k) for k, v in status.items() if v == "survived"}
        doc = {"module": module["path"], "tests": present, "label": label, "baseline": baseline,
               "finished": finished, "wall_s": round(time.time() - t0, 1), "status": status, "survivors": survivors,
               "n_mutants": n_mutants}
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    (RESULTS / label).mkdir(parents=True, exist_ok=True)
    (RESULTS / label / f"{module['name']}.json").write_text(json.dumps(doc, indent=1, sort_keys=True))
    return doc


def _count(doc: dict | None) -> dict:
    if doc is None:
        return {}
    out: dict[str, int] = {}
    for v in doc["status"].values():
        out[v] = out.get(v, 0) + 1
    return out


def _squeeze(text: str) -> str:
    return re.sub(r"[\s,]", "", text)


def _cell(counts: dict, key: str) -> str:
    return str(counts.get(key, 0)) if counts else "-"


def _reason(name: str, diff: str, reasons: dict) -> str | None:
    if name in reasons.get("mutant", {}):
        return reasons["mutant"][name]
    for rule in reasons.get("pattern", []):
        if rule.get("module") and rule["module"] not in name:  # a rule written for one module's formulas
            continue
        if re.search(rule["regex"], diff, re.S):
            return rule["reason"]
    minus = [x[2:] for x in diff.splitlines() if x.startswith("- ")]
    plus = [x[2:] for x in diff.splitlines() if x.startswith("+ ")]
    for rule in reasons.get("drop", []):  # the mutant only drops `token` (e.g. an argument) from one line
        if len(minus) == 1 == len(plus):
            tok, line = rule["token"], minus[0]
            cuts = [line[:i] + line[i + len(tok):] for i in range(len(line)) if line.startswith(tok, i)]
            if any(_squeeze(cut) == _squeeze(plus[0]) for cut in cuts):  # any one occurrence of the token
                return rule["reason"]
    return None


def report() -> str:
    """survivors.md from results/before and results/after (module docstring)."""
    reasons = tomllib.loads((HERE / "reasons.toml").read_text())
    lines = ["# Surviving mutants on the proof path", "",
             "Made by `python benchmarks/mutation/run.py --report` from `benchmarks/mutation/results/` (mutmut 3,",
             "one module at a time against the tests named in `modules.toml`; `before`: tests/ as on main before",
             "issue #20's tests, `after`: this branch).  killed / survived / no tests (the function is not reached by",
             "the module's test subset) / other (timeout, segfault, not checked).", "",
             "| module | mutants | killed before | survived before | killed after | survived after | no tests | "
             "other | justified | needs a test |", "|---|---|---|---|---|---|---|---|---|---|"]
    details = []
    for module in load_modules():
        docs = {}
        for label in ("before", "after"):
            p = RESULTS / label / f"{module['name']}.json"
            docs[label] = json.loads(p.read_text()) if p.exists() else None
        b, a = _count(docs["before"]), _count(docs["after"])
        if not b and not a:
            lines.append(f"| {module['path']} | not run | | | | | | | | |")
            continue
        final = docs["after"] or docs["before"]
        total = len(final["status"])
        other = total - sum(_count(final).get(k, 0) for k in ("killed", "survived", "no tests"))
        justified, todo = [], []
        for name, diff in sorted(final["survivors"].items()):
            why = _reason(name, diff, reasons)
            (justified if why else todo).append((name, diff, why))
        lines.append(f"| {module['path']} | {total} | {_cell(b, 'killed')} | {_cell(b, 'survived')} | "
                     f"{_cell(a, 'killed')} | {_cell(a, 'survived')} | {_count(final).get('no tests', 0)} | {other} | "
                     f"{len(justified)} | {len(todo)} |")
        notes = []
        if docs["before"] and docs["before"].get("inferred_from"):
            before, src = docs["before"], docs["before"]["inferred_from"]
            inferred = _count({"status": {k: before["status"][k] for k in before["inferred"]}})
            unrun = len(before["status"]) - sum(b.get(k, 0) for k in ("killed", "survived", "no tests"))
            notes.append(f"`{module['path']}`: before = only the mutants killed under `{src}` were run "
                         f"(`--killed-of {src}`); {inferred.get('survived', 0)} survived and "
                         f"{inferred.get('no tests', 0)} had no tests under `{src}`, whose tests contain the "
                         f"before tests, and count so before without a run; {unrun} timed out or were not "
                         "checked before (never counted as killed).")
        if not final.get("finished", True):
            notes.append(f"`{module['path']}`: the last run stopped at its timeout; unchecked mutants count as other.")
        if justified or todo or notes:
            details.append(f"\n## {module['path']}\n")
            details += [f"{x}\n" for x in notes]
            for name, diff, why in todo + justified:
                short = name.split(".")[-1]
                change = " / ".join(x.strip() for x in diff.splitlines())[:160]
                details.append(f"- `{short}`: {why or '**needs a test**'}  \n  `{change}`")
    lines += details
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modules", help="comma-separated names from modules.toml (default: all)")
    ap.add_argument("--label", default="after", help="results/<label>/ (before | after)")
    ap.add_argument("--baseline", help="git revision whose tests/ to use (e.g. main) instead of the work tree's")
    ap.add_argument("--max-children", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per module")
    ap.add_argument("--survivors-of", help="re-run only the mutants not killed under results/<label>/ (e.g. before)")
    ap.add_argument("--only-survived", action="store_true",
                    help="with --survivors-of: re-run only the mutants that survived (not the unchecked ones)")
    ap.add_argument("--only-status", help="with --survivors-of: re-run only the mutants of these comma-separated "
                    "statuses (e.g. 'not checked' to finish a run stopped at its timeout)")
    ap.add_argument("--only-unchecked", action="store_true",
                    help="with --survivors-of: re-run only the mutants a run stopped before checking")
    ap.add_argument("--killed-of", help="run only the mutants killed under results/<label>/ (e.g. after, for a "
                    "before run); its survivors and no-tests mutants are stored as such without a run (the tests "
                    "only grew since the baseline), its other statuses as 'not checked' (module docstring)")
    ap.add_argument("--only-unjustified", action="store_true",
                    help="with --survivors-of: re-run only the survivors without a reason in reasons.toml")
    ap.add_argument("--names", help="with --survivors-of: also re-run these comma-separated mutants (e.g. the mutants "
                    "of a function changed since that run, or new ones it lacks)")
    ap.add_argument("--report", action="store_true", help="only rewrite survivors.md")
    args = ap.parse_args(argv)
    if args.killed_of and args.survivors_of:
        ap.error("--killed-of and --survivors-of select mutants in two different ways; give one")
    if not args.report:
        by_name = {m["name"]: m for m in load_modules()}
        wanted = list(by_name) if not args.modules else args.modules.split(",")  # in the order given
        unknown = [w for w in wanted if w not in by_name]
        if unknown:
            ap.error(f"unknown modules {unknown}; modules.toml has {sorted(by_name)}")
        for module in (by_name[w] for w in wanted):
            names = prev_doc = None
            if args.survivors_of:
                prev = RESULTS / args.survivors_of / f"{module['name']}.json"
                prev_doc = json.loads(prev.read_text()) if prev.exists() else None  # read first: label may be it
                keep = ("survived",) if args.only_survived else None      # else every status but killed
                keep = tuple(args.only_status.split(",")) if args.only_status else keep
                keep = ("not checked",) if args.only_unchecked else keep
                names = (sorted(k for k, v in prev_doc["status"].items()
                                if (v in keep if keep else v != "killed"))  # new tests may reach "no tests" ones
                         if prev_doc else None)
                if names and args.only_unjustified:  # survivors with a written reason stay as they are
                    reasons = tomllib.loads((HERE / "reasons.toml").read_text())
                    names = [k for k in names if prev_doc["status"][k] == "survived"
                             and _reason(k, prev_doc["survivors"].get(k, ""), reasons) is None]
                if args.names:
                    names = sorted(set(names or []) | set(args.names.split(",")))
                if names == []:
                    continue
            src_doc = None
            if args.killed_of:
                src = RESULTS / args.killed_of / f"{module['name']}.json"
                if not src.exists():
                    ap.error(f"--killed-of {args.killed_of}: no {src}")
                src_doc = json.loads(src.read_text())
                names = sorted(k for k, v in src_doc["status"].items() if v == "killed")
            doc = run_module(module, args.label, args.baseline, args.max_children, args.timeout, names)
            if src_doc is not None:
                if doc["n_mutants"] != len(src_doc["status"]):
                    print(f"{module['name']}: WARNING {doc['n_mutants']} mutants now, {len(src_doc['status'])} under "
                          f"{args.killed_of}: the module changed since, the inference does not hold", flush=True)
                inferred = {k: v for k, v in src_doc["status"].items() if v in ("survived", "no tests")}
                unrun = {k: "not checked" for k, v in src_doc["status"].items()  # timeout, segfault, not checked
                         if v != "killed" and k not in inferred}
                doc["status"] = {**inferred, **unrun, **doc["status"]}
                doc["survivors"] = {**{k: src_doc["survivors"][k] for k, v in inferred.items() if v == "survived"},
                                    **doc["survivors"]}
                doc["inferred"], doc["inferred_from"] = sorted(inferred), args.killed_of
                (RESULTS / args.label / f"{module['name']}.json").write_text(json.dumps(doc, indent=1, sort_keys=True))
            if prev_doc is not None:  # the mutants killed before stay killed: the tests only grew
                doc["status"] = {**prev_doc["status"], **doc["status"]}
                doc["survivors"] = {**{k: v for k, v in prev_doc.get("survivors", {}).items()  # not re-run here
                                       if doc["status"].get(k) == "survived"}, **doc["survivors"]}
                doc["rerun_of"] = args.survivors_of
                for key in ("inferred", "inferred_from"):  # a resumed --killed-of run keeps what it inferred
                    if key in prev_doc and key not in doc:
                        doc[key] = [k for k in prev_doc[key] if k not in names] if key == "inferred" else prev_doc[key]
                (RESULTS / args.label / f"{module['name']}.json").write_text(json.dumps(doc, indent=1, sort_keys=True))
            print(f"{module['name']}: {_count(doc)} in {doc['wall_s']} s", flush=True)
    (HERE / "survivors.md").write_text(report())
    return 0


if __name__ == "__main__":
    sys.exit(main())
