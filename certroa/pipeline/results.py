"""The `results.json` schema written by `certroa run` (documented in docs/outputs.md).

Top level:

    schema     "certroa.results/1"
    case, n, state_names, seed, smoke
    state_units  (optional) the unit of each state, e.g. "rad", "rad/s" (figures' axes)
    paper        (optional) the case file's `[paper]` table (published values and their source), or null
    settings   every setting that changes an answer (evaluation, budget, per-stage settings, oracle, truth)
    methods    {method: MethodEntry}, see `METHOD_KEYS`
    truth      null, or {"slices": {name: pct}, "mean_pct", "box_pct", "grid", "box_samples", "oracle"}
    timings    wall and CPU seconds and peak resident MB per stage and method, the mask cache's rows
               {"stages", "stages_cpu", "methods", "methods_cpu", "peak_mb", "contains", "executor", "total_s",
               "total_cpu_s"} (`pipeline.timing`, docs/outputs.md)
    system     the System's identity: fingerprint, name, n, case {path, sha256, text} (`System.identity()`)
    complete   false while methods are missing (the file is written after every method and on Ctrl-C)
    provenance certroa and dependency versions, timestamp, machine, command line (`pipeline.provenance`)
`timings` and `provenance` are the only blocks that change between two runs with the same seed
(`comparable` drops them).  `system`, `complete` and `provenance` are written by every run and optional when
read (files of earlier versions lack them).

A method entry: `status` (a Region status, `failed` when the stage raised an error, `skipped` when it could not
finish on this system and was not run (`error` says why, e.g. the verifier's first grid over its cell budget at
this n), `missing` when it has not run: interrupted, or still running),
`kind`, `region` (path relative to the run directory, loadable by `certroa.load_region`), `slices`
({"x1,x3": pct}), `slices_stderr`, `mean_pct`, `grid` (exact-grid variant with bracket, or null), `box_pct`,
`box_stderr`, `queries` (oracle queries, null where they do not apply), `history` (per expansion round, or
null), `summary` (selected evidence), `truth` (null, or {"slices": {name: comparison}, "box": comparison}),
`audit` (null, or `certroa.evaluation.audit.AuditResult.to_dict()`: samples, unstable, confidence, eps, seed,
...; its samples are oracle simulations apart from `queries`; or `{error}` when the region could not be
sampled), `error` (null, or why the method has no region),
and `proof` (null, or the kind and digest of the region's proof record; `kind` is `verified` only when that record
holds for the run's system).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from certroa.errors import ConfigError

SCHEMA = "certroa.results/1"
TOP_KEYS = ("schema", "case", "n", "state_names", "seed", "smoke", "settings", "methods", "truth", "timings")
METHOD_KEYS = ("status", "kind", "region", "slices", "slices_stderr", "mean_pct", "grid", "box_pct", "box_stderr",
               "queries", "history", "summary", "truth", "error")
#: statuses a method entry may carry: a Region's, or why there is no region
METHOD_STATUSES = ("verified", "refuted", "inconclusive", "estimated", "failed", "skipped", "missing")
#: keys every run writes but older files may lack
OPTIONAL_TOP_KEYS = ("system", "complete", "provenance")
OPTIONAL_METHOD_KEYS = ("proof", "audit")
#: blocks that differ between two runs with the same settings and seed
VOLATILE_KEYS = ("timings", "provenance")
COMPARISON_KEYS = ("truth_pct", "claimed_pct", "coverage_pct", "false_inclusion_pct", "n_points", "n_false")


def empty_method(status: str, error: str | None = None) -> dict:
    """A method entry with no region (status `failed`, `skipped` or `missing`)."""
    entry = {k: None for k in METHOD_KEYS + OPTIONAL_METHOD_KEYS}
    entry.update(status=status, error=error, slices={}, slices_stderr={})
    return entry


def _fail(msg: str):
    raise ConfigError(f"results.json does not follow {SCHEMA}: {msg}")


def _check_pct(value, where: str) -> None:
    if value is None:
        return
    if not isinstance(value, (int, float)) or (not math.isnan(value) and not -1e-9 <= value <= 100 + 1e-9):
        _fail(f"{where} must be a percentage in [0, 100], got {value!r}")


def validate(doc: dict) -> dict:
    """Check `doc` against the schema; returns it, or raises `ConfigError` naming the first violation."""
    if not isinstance(doc, dict):
        _fail("the top level must be an object")
    missing = [k for k in TOP_KEYS if k not in doc]
    if missing:
        _fail(f"missing top-level key(s) {missing}")
    if doc["schema"] != SCHEMA:
        _fail(f"schema is {doc['schema']!r}, expected {SCHEMA!r}")
    if not isinstance(doc["n"], int) or doc["n"] < 1 or len(doc["state_names"]) != doc["n"]:
        _fail("n must be a positive integer with one state name per coordinate")
    if not isinstance(doc["methods"], dict):
        _fail("methods must be an object {method: entry}")
    for name, m in doc["methods"].items():
        miss = [k for k in METHOD_KEYS if k not in m]
        if miss:
            _fail(f"method {name!r} lacks key(s) {miss}")
        if m["status"] not in METHOD_STATUSES:
            _fail(f"method {name!r} has status {m['status']!r}, expected one of {METHOD_STATUSES}")
        if m["status"] in ("failed", "skipped", "missing"):
            if not m["error"]:
                _fail(f"method {name!r} is {m['status']} but gives no error message")
            continue
        if not m["region"]:
            _fail(f"method {name!r} has status {m['status']!r} but no region file")
        for s, v in m["slices"].items():
            _check_pct(v, f"methods.{name}.slices[{s!r}]")
        _check_pct(m["mean_pct"], f"methods.{name}.mean_pct")
        _check_pct(m["box_pct"], f"methods.{name}.box_pct")
        if m["queries"] is not None and (not isinstance(m["queries"], int) or m["queries"] < 0):
            _fail(f"methods.{name}.queries must be a non-negative integer or null")
        if m["truth"] is not None:
            for s, c in m["truth"].get("slices", {}).items():
                miss = [k for k in COMPARISON_KEYS if k not in c]
                if miss:
                    _fail(f"methods.{name}.truth.slices[{s!r}] lacks {miss}")
    if doc["truth"] is not None:
        for s, v in doc["truth"].get("slices", {}).items():
            _check_pct(v, f"truth.slices[{s!r}]")
    return doc


def comparable(doc: dict) -> dict:
    """`doc` without its `timings` and `provenance` blocks: two runs with the same settings and seed give equal
    `comparable` docs."""
    return {k: v for k, v in doc.items() if k not in VOLATILE_KEYS}


def resume_problems(doc: dict, system, case_settings: dict) -> list[str]:
    """Why the run recorded in `doc` cannot be continued with `system` and these settings (`[]`: it can)."""
    out = []
    rec = doc.get("system") or {}
    if rec.get("fingerprint") != system.fingerprint:
        out.append(f"it was made for another system (fingerprint {str(rec.get('fingerprint'))[:12]}..., this case "
                   f"{system.fingerprint[:12]}...)")
    case, now = rec.get("case") or {}, system.case_source or {}
    if case.get("sha256") != now.get("sha256"):
        out.append("the case file differs from the one it was run with")
    old = (doc.get("settings") or {}).get("case_settings")
    new = _clean(case_settings)
    if old != new:
        diff = sorted(f"[{t}] {k}" for t in set(old or {}) | set(new) for k in
                      set((old or {}).get(t, {})) | set(new.get(t, {}))
                      if (old or {}).get(t, {}).get(k) != new.get(t, {}).get(k))
        out.append(f"its settings differ ({', '.join(diff[:6]) or 'not recorded'})")
    return out


def _clean(obj):
    """JSON-able copy: NaN/inf -> null (JSON has neither), numpy scalars -> Python."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        try:
            obj = obj.item()
        except (ValueError, AttributeError):
            return _clean(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write(doc: dict, path: str | Path) -> Path:
    """Validate and write `doc` as indented JSON; returns the path."""
    doc = validate(_clean(doc))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=2, sort_keys=False) + "\n")
    return path


def read(path: str | Path) -> dict:
    """Read and validate a results file (a run directory or the json file itself)."""
    path = Path(path)
    if path.is_dir():
        path = path / "results.json"
    if not path.exists():
        raise ConfigError(f"no results file at {str(path)!r}; run `certroa run CASE --out DIR` first")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not valid JSON ({exc})") from None
    return validate(doc)
