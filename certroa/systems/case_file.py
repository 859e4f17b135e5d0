"""Read a TOML case file into a `System`, validating every key (schema in README.md)."""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path

from certroa.errors import CaseError
from certroa.systems.generic import from_equations
from certroa.systems.network import network
from certroa.systems.network_table import parse_network
from certroa.systems.smib import smib
from certroa.systems.system import EvaluationSettings, System

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Top-level tables a case file may hold besides [system]; each stage validates its own table.
STAGE_TABLES = ("oracle", "certificate", "neural", "expansion", "pipeline")
_TOP = {"name", "description", "source", "system", "evaluation", *STAGE_TABLES}


def builtin_cases() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("certroa.cases").iterdir() if p.name.endswith(".toml"))


def resolve(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.exists():
            raise CaseError(f"case file {str(p)!r} does not exist")
        return p
    candidate = resources.files("certroa.cases") / f"{name_or_path}.toml"
    if not candidate.is_file():
        raise CaseError(f"unknown case {str(name_or_path)!r}: give a path to a TOML file or one of {builtin_cases()}")
    return Path(str(candidate))


def load_case(name_or_path: str | Path) -> System:
    """Load a built-in case (`"case1"`, `"case2"`, `"case3"`) or a user TOML file; returns the System."""
    path = resolve(name_or_path)
    try:
        doc = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{path}: malformed TOML: {exc}") from None
    return from_dict(doc, default_name=path.stem)


def _number(table: dict, key: str, where: str, required: bool = True, default: float = 0.0) -> float:
    if key not in table:
        if required:
            raise CaseError(f"{where}: missing required key {key!r}")
        return default
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise CaseError(f"{where}: {key!r} must be a number, got {v!r}")
    return float(v)


def _check_keys(table: dict, allowed: set, where: str) -> None:
    if not isinstance(table, dict):
        raise CaseError(f"{where} must be a table")
    unknown = set(table) - allowed
    if unknown:
        raise CaseError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}")


def _evaluation(doc: dict, n_hint: int | None) -> EvaluationSettings:
    ev = doc.get("evaluation", {})
    _check_keys(ev, {"window", "samples", "slices"}, "[evaluation]")
    window = _number(ev, "window", "[evaluation]", required=False, default=0.8)
    if not window > 0:
        raise CaseError(f"[evaluation]: window must be positive, got {window}")
    samples = int(_number(ev, "samples", "[evaluation]", required=False, default=100_000))
    slices = ev.get("slices", "all")
    pairs: list[tuple[int, int]] = []
    if slices != "all":
        if not isinstance(slices, list):
            raise CaseError("[evaluation]: slices must be \"all\" or a list such as [\"x1,x2\", \"x1,x3\"]")
        for s in slices:
            try:
                a, b = (int(t.strip().lstrip("x")) - 1 for t in str(s).split(","))
            except ValueError:
                raise CaseError(f"[evaluation]: slice {s!r} is not of the form \"x1,x3\"") from None
            if n_hint is not None and not (0 <= a < n_hint and 0 <= b < n_hint and a != b):
                raise CaseError(f"[evaluation]: slice {s!r} needs two different coordinates among x1..x{n_hint}")
            pairs.append((a, b))
    return EvaluationSettings(window=window, samples=samples, slices=tuple(pairs))


def from_dict(doc: dict, default_name: str = "case") -> System:
    """Build a System from a parsed case document (the TOML schema as a dict)."""
    _check_keys(doc, _TOP, "case file")
    name = str(doc.get("name", default_name))
    if "system" not in doc:
        raise CaseError(f"{name}: missing [system] table")
    s = doc["system"]
    if not isinstance(s, dict) or "kind" not in s:
        raise CaseError(f"{name}: [system] needs kind = \"smib\", \"network\" or \"generic\"")
    settings = {k: dict(doc[k]) for k in STAGE_TABLES if k in doc}
    kind = s["kind"]
    if kind == "smib":
        _check_keys(s, {"kind", "M", "D", "Pm", "Pmax"}, f"{name}: [system]")
        args = {k: _number(s, k, f"{name}: [system]") for k in ("M", "D", "Pm", "Pmax")}
        return smib(**args, name=name, evaluation=_evaluation(doc, 2), settings=settings)
    if kind == "network":
        units, lines, buses = parse_network(s, name)
        n = 2 * (len(units) - 1)
        return network(units, lines, name=name, evaluation=_evaluation(doc, n), settings=settings, buses=buses)
    if kind == "generic":
        _check_keys(s, {"kind", "equations", "params"}, f"{name}: [system]")
        eqs = s.get("equations")
        n = len(eqs) if isinstance(eqs, list) else None
        return from_equations(eqs, s.get("params"), name=name, evaluation=_evaluation(doc, n), settings=settings)
    raise CaseError(f"{name}: unknown system kind {kind!r}; use \"smib\", \"network\" or \"generic\"")
