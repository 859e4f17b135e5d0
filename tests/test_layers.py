"""The import graph of the package: imports point down the layers only, no string imports, no private reach-ins.

Layers (docs/architecture.md): 0 errors, digest, settings, systems, regions; 1 oracle, certificates; 2 active;
3 evaluation, interop, export; 4 pipeline, cli, commands (and the package root, which registers every Region type);
`testing.py` may import anything.  Every `import` statement is read from the source with `ast`, function-level
ones included.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "certroa"
LAYERS = {"errors": 0, "digest": 0, "threads": 0, "version": 0, "settings": 0, "systems": 0, "regions": 0, "cases": 0,
          "oracle": 1, "certificates": 1,
          "active": 2, "evaluation": 3, "interop": 3, "export": 3,
          "pipeline": 4, "cli": 4, "commands": 4, "__main__": 4, "__init__": 4}
FREE = {"testing"}
#: within layer 0, settings build from tables alone: they import no model, region or stage
ONLY = {"settings": {"errors", "settings"}}
FORBIDDEN_SAME_LAYER = {("oracle", "certificates")}  # the oracle takes any verified Region, not a certifier


def _modules():
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        yield ".".join(("certroa",) + rel.parts), rel.parts[0], path


def _imports(path: Path, module: str):
    """`(line, target module, names)` of every import of a certroa module in the file."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "certroa":
                    yield node.lineno, a.name, []
        elif isinstance(node, ast.ImportFrom):
            target = node.module or ""
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([target] if target else []))
            if target.split(".")[0] == "certroa":
                yield node.lineno, target, [a.name for a in node.names]


def _top(target: str) -> str:
    parts = target.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


MODULES = list(_modules())


@pytest.mark.parametrize(("module", "top", "path"), MODULES, ids=[m for m, _, _ in MODULES])
def test_imports_point_down(module, top, path):
    if top in FREE:
        return
    layer = LAYERS[top]
    for line, target, names in _imports(path, module):
        dest = _top(target)
        if dest in FREE:
            pytest.fail(f"{module}:{line} imports {target}: the test helpers are imported by tests only")
        if dest == "__init__" and names:  # `from certroa import X`: X may be a subpackage
            dests = [n if n in LAYERS else "__init__" for n in names]
        else:
            dests = [dest]
        for d in dests:
            assert LAYERS[d] <= layer, f"{module}:{line} imports {target} (layer {LAYERS[d]} above {layer})"
            assert (top, d) not in FORBIDDEN_SAME_LAYER, f"{module}:{line} imports {target}"
            if top in ONLY:
                assert d in ONLY[top], f"{module}:{line}: {top} may import only {sorted(ONLY[top])}, not {target}"


@pytest.mark.parametrize(("module", "top", "path"), MODULES, ids=[m for m, _, _ in MODULES])
def test_no_string_imports_and_no_private_reach_ins(module, top, path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom):  # package data and installed versions are fine
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [f"{node.module}.{a.name}" for a in node.names]
            loaders = [n for n in names if n.split(".")[0] in ("importlib", "pkgutil")
                       and n not in ("importlib.resources", "importlib.metadata")]
            assert not loaders, f"{module}:{node.lineno} loads modules by name ({loaders})"
        if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", "")) in (
                "__import__", "import_module"):
            pytest.fail(f"{module}:{node.lineno} imports by a string")
    for line, target, names in _imports(path, module):
        private = [n for n in names if n.startswith("_") and n != "__version__"]
        assert not private, f"{module}:{line} reaches into {target} for private {private}; make them public"


def test_every_package_has_a_layer():
    assert {top for _, top, _ in MODULES} <= set(LAYERS) | FREE
