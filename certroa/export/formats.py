"""Writers of `certroa export --format json|python|casadi`.

* json: `F.json` (the export document) and, next to it, `certroa_evaluator.py` (numpy only) that reads it.
* python: one self-contained `F.py`: the evaluator's code with the document embedded; `import F; F.contains(X)`.
* casadi: `F.casadi`, a CasADi Function `region(x) -> (g, inside)` with `g(x) <= 0` exactly on the set (for a
  sublevel set `g = max(V - c, box violation)`, for a union the minimum of its members'), saved by
  `Function.save` and read with `casadi.Function.load`; plus `F.json` for the claim.  The GP readout's
  membership (certified raster cells joined to the core) is no closed-form expression: export it as json/python.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from certroa.errors import ConfigError
from certroa.export import evaluator

FORMATS = ("json", "python", "casadi")
EVALUATOR_NAME = "certroa_evaluator.py"


def evaluator_source() -> str:
    """The text of the standalone evaluator (`certroa/export/evaluator.py`)."""
    return Path(evaluator.__file__).read_text(encoding="utf-8")


def write_json(doc: dict, path) -> list[Path]:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    ev = path.parent / EVALUATOR_NAME
    shutil.copyfile(evaluator.__file__, ev)
    return [path, ev]


def write_python(doc: dict, path) -> list[Path]:
    path = Path(path)
    if not path.stem.isidentifier():
        raise ConfigError(f"{path.name}: a Python export needs a file name that is a module name (e.g. region.py)")
    path.parent.mkdir(parents=True, exist_ok=True)
    src = evaluator_source().replace('if __name__ == "__main__":\n    sys.exit(main())\n', "")
    text = json.dumps(doc, separators=(",", ":"), allow_nan=False)
    path.write_text(src + f'''

# -- the exported region ------------------------------------------------------------------------------------
DOCUMENT = load({text!r})
CLAIM = DOCUMENT["claim"]


def region_contains(X):
    """`(m,)` bool: which of the `(m, {doc['n']})` states lie in the exported region."""
    return contains(DOCUMENT, X)


if __name__ == "__main__":
    if len(sys.argv) == 2:
        for flag in region_contains(_read_points(sys.argv[1])):
            print(int(flag))
    else:
        print(json.dumps({{k: DOCUMENT[k] for k in ("name", "n", "type", "kind", "status", "claim", "system")}},
                         indent=1))
''', encoding="utf-8")
    return [path]


def write_casadi(region, doc: dict, path) -> list[Path]:
    from certroa.export.casadi_function import region_function

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    region_function(region).save(str(path))
    side = path.with_suffix(".json")
    return [path, *write_json(doc, side)[:1]]


def write_export(region, path, fmt: str = "json", system=None) -> list[Path]:
    """Export `region` to `path` in format `fmt` (`FORMATS`); returns the files written."""
    from certroa.export.document import export_document

    if fmt not in FORMATS:
        raise ConfigError(f"export format must be one of {list(FORMATS)}, got {fmt!r}")
    doc = export_document(region, system)
    if fmt == "json":
        return write_json(doc, path)
    if fmt == "python":
        return write_python(doc, path)
    return write_casadi(region, doc, path)
