"""Read a TOML case file into a `System`, validating every key (schema in README.md).

Every stage table (`CaseSettings.tables()`) is built into its settings object here, so a mistake in any table
is reported when the case is loaded; the mistakes of all tables (and the first one of `[system]`) are reported
together, in one `CaseError`.
"""

from __future__ import annotations

import hashlib
import math
import sys
from importlib import resources
from pathlib import Path

from certroa.errors import CaseError, CertroaError
from certroa.settings import CaseSettings
from certroa.systems.generic import from_equations
from certroa.systems.network import network
from certroa.systems.network_table import parse_network
from certroa.systems.smib import smib
from certroa.systems.system import System

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Top-level tables a case file may hold besides [system]: one per stage (`CaseSettings`).
STAGE_TABLES = CaseSettings.tables()
_TOP = {"name", "description", "source", "system", *STAGE_TABLES}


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
    if path.is_dir():
        raise CaseError(f"{path} is a directory; give a TOML case file or one of {builtin_cases()}")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise CaseError(f"{path}: cannot read the case file ({type(exc).__name__}); give a UTF-8 TOML file") from None
    system = from_text(text, default_name=path.stem, where=str(path))
    system.case_source = source_of(path, text)
    return system


def source_of(path: Path, text: str) -> dict:
    """`{"path", "sha256", "text"}` of a case file, as results and region files record it."""
    return {"path": str(Path(path).resolve()), "sha256": hashlib.sha256(text.encode()).hexdigest(), "text": text}


def from_text(text: str, default_name: str = "case", where: str = "case file") -> System:
    """Build a System from the text of a TOML case file (`where` names it in errors)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{where}: malformed TOML: {exc}") from None
    return from_dict(doc, default_name=default_name)


def load_recorded(origin: dict) -> System:
    """The system a results or region file records (`System.identity()`): its case file if it still exists
    unchanged (sha256), else the case text stored in the file; CaseError when neither is there or the system
    built has another fingerprint."""
    case = origin.get("case") if isinstance(origin, dict) else None
    if not isinstance(case, dict):
        raise CaseError("the file records no case file; pass --case CASE")
    path, text = case.get("path"), case.get("text")
    p = Path(path) if isinstance(path, str) else None
    if p is not None and p.is_file():
        try:
            current = p.read_text()
        except (OSError, UnicodeDecodeError):
            current = None
        if current is not None and hashlib.sha256(current.encode()).hexdigest() == case.get("sha256"):
            text = current
    if not isinstance(text, str):
        raise CaseError(f"the recorded case file {path!r} is gone or changed and its text is not stored; pass --case")
    system = from_text(text, default_name=Path(path).stem if p is not None else "case", where=f"recorded case {path}")
    system.case_source = {"path": path, "sha256": hashlib.sha256(text.encode()).hexdigest(), "text": text}
    fp = origin.get("fingerprint")
    if fp is not None and system.fingerprint != fp:
        raise CaseError(f"the recorded case {path!r} builds another system than the one recorded (fingerprint "
                        f"{system.fingerprint[:12]}... vs {str(fp)[:12]}...); pass --case with the case it was made "
                        "for")
    return system


def case_summary(name_or_path: str | Path) -> dict:
    """`{name, kind, n, description, path}` of a case file, read without building the model (`certroa cases`)."""
    path = resolve(name_or_path)
    try:
        doc = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{path}: malformed TOML: {exc}") from None
    s = doc.get("system")
    return {"name": str(doc.get("name", path.stem)), "kind": s.get("kind") if isinstance(s, dict) else None,
            "n": dimension(s), "description": str(doc.get("description", "")), "path": path}


def number(table: dict, key: str, where: str, required: bool = True, default: float = 0.0) -> float:
    """`table[key]` as a float, or `default` when missing and not `required`; CaseError naming `where` otherwise."""
    if key not in table:
        if required:
            raise CaseError(f"{where}: missing required key {key!r}")
        return default
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise CaseError(f"{where}: {key!r} must be a number, got {v!r}")
    if not math.isfinite(v):
        raise CaseError(f"{where}: {key!r} must be a finite number, got {v!r}")
    return float(v)


def check_keys(table: dict, allowed: set, where: str) -> None:
    """CaseError unless `table` is a table whose keys are all in `allowed`."""
    if not isinstance(table, dict):
        raise CaseError(f"{where} must be a table")
    unknown = set(table) - allowed
    if unknown:
        raise CaseError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}")


def dimension(s) -> int | None:
    """The state dimension a `[system]` table will have, if it can be told before the model is built."""
    if not isinstance(s, dict):
        return None
    if s.get("kind") == "smib":
        return 2
    if s.get("kind") == "network" and isinstance(s.get("unit"), list):
        return 2 * (len(s["unit"]) - 1)
    if s.get("kind") == "generic" and isinstance(s.get("equations"), list):
        return len(s["equations"])
    return None


def from_dict(doc: dict, default_name: str = "case") -> System:
    """Build a System from a parsed case document (the TOML schema as a dict).

    Raises:
        CaseError: listing every mistake of the stage tables (and the first of the model), when there are
            several; a single mistake of the model keeps its own type (`CaseError` or `ModelError`).
    """
    problems: list[str] = []
    try:
        check_keys(doc, _TOP, "case file")
    except CaseError as exc:
        problems.append(str(exc))
    settings = CaseSettings.from_doc(doc, problems=problems, n=dimension(doc.get("system")))
    try:
        system = _build(doc, default_name, settings)
    except CertroaError as exc:
        if not problems:
            raise
        problems.append(str(exc))
    if problems:
        raise CaseError(problems=problems)
    return system


def _build(doc: dict, default_name: str, settings: CaseSettings) -> System:
    name = str(doc.get("name", default_name))
    if "system" not in doc:
        raise CaseError(f"{name}: missing [system] table")
    s = doc["system"]
    if not isinstance(s, dict) or "kind" not in s:
        raise CaseError(f"{name}: [system] needs kind = \"smib\", \"network\" or \"generic\"")
    kind = s["kind"]
    if kind == "smib":
        check_keys(s, {"kind", "M", "D", "Pm", "Pmax"}, f"{name}: [system]")
        args = {k: number(s, k, f"{name}: [system]") for k in ("M", "D", "Pm", "Pmax")}
        return smib(**args, name=name, settings=settings)
    if kind == "network":
        units, lines, buses = parse_network(s, name)
        return network(units, lines, name=name, settings=settings, buses=buses)
    if kind == "generic":
        check_keys(s, {"kind", "equations", "params", "state_names", "state_units"}, f"{name}: [system]")
        eqs = s.get("equations")
        return from_equations(eqs, s.get("params"), name=name, settings=settings, state_names=s.get("state_names"),
                              state_units=s.get("state_units"))
    raise CaseError(f"{name}: unknown system kind {kind!r}; use \"smib\", \"network\" or \"generic\"")
