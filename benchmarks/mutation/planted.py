"""The planted bugs of issue #20, each applied to a scratch copy and run against the tests meant to kill it.

    nice -n 10 python benchmarks/mutation/planted.py [--only SUBSTRING]     # writes benchmarks/mutation/planted.md

`planted.toml` lists them (file, old -> new source text, tests).  Per bug: copy `certroa/`, `tests/` and
`pyproject.toml` to a temporary folder, patch, run `python -m pytest -x -q TESTS` there with PYTHONPATH at that
folder, and record "killed" when the run fails (and "survived" when it passes).  The production code is never
touched.  Complements `run.py` (mutmut's generated mutants): these are the hand-made bugs the issue found surviving.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import tomllib

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def run_one(m: dict) -> tuple[str, float, str]:
    tmp = Path(tempfile.mkdtemp(prefix="planted_"))
    try:
        for d in ("certroa", "tests"):
            shutil.copytree(ROOT / d, tmp / d, ignore=shutil.ignore_patterns("__pycache__", ".hypothesis"))
        shutil.copy(ROOT / "pyproject.toml", tmp / "pyproject.toml")
        target = tmp / m["file"]
        text = target.read_text()
        if text.count(m["old"]) != 1:
            return "patch not applicable", 0.0, f"`old` occurs {text.count(m['old'])} times in {m['file']}"
        target.write_text(text.replace(m["old"], m["new"]))
        env = {**os.environ, "PYTHONPATH": str(tmp), "CERTROA_SMOKE": "1", "MPLBACKEND": "Agg"}
        t0 = time.time()
        p = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *m["tests"]],
                           cwd=tmp, env=env, capture_output=True, text=True)
        out = p.stdout.splitlines()
        lines = [x for x in out if x.startswith("FAILED")] or [x for x in out if x.startswith("=") or " passed" in x]
        return ("killed" if p.returncode == 1 else "survived" if p.returncode == 0 else f"rc {p.returncode}",
                time.time() - t0, (lines[0] if lines else "")[:140])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="run only the bugs whose name contains this text")
    args = ap.parse_args(argv)
    bugs = tomllib.loads((HERE / "planted.toml").read_text())["mutant"]
    store = HERE / "results" / "planted.json"
    done = json.loads(store.read_text()) if store.exists() else {}
    for m in bugs:
        if args.only and args.only not in m["name"]:
            continue
        status, secs, line = run_one(m)
        print(f"{m['name']}: {status} ({secs:.0f} s) {line}", flush=True)
        done[m["name"]] = {"status": status, "seconds": round(secs), "first_failure": line}
    store.parent.mkdir(parents=True, exist_ok=True)
    store.write_text(json.dumps(done, indent=1, sort_keys=True))
    rows = ["# Planted bugs of issue #20 against their tests", "",
            "Made by `python benchmarks/mutation/planted.py` (each bug patched into a scratch copy, its tests run",
            "there; `killed`: the tests fail).  The bugs and their tests: `planted.toml`.", "",
            "| planted bug | file | tests | result | first failure |", "|---|---|---|---|---|"]
    for m in bugs:
        r = done.get(m["name"], {"status": "not run", "first_failure": ""})
        rows.append(f"| {m['name']} | `{m['file']}` | {', '.join(f'`{t}`' for t in m['tests'])} | {r['status']} | "
                    f"{r['first_failure'].replace('|', '/')} |")
    (HERE / "planted.md").write_text("\n".join(rows) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
