"""`certroa export` round trips: every region type's exported set, evaluated WITHOUT certroa (the standalone
evaluator in a subprocess where `import certroa` fails), equals `Region.contains` on 10^4 states; the Python
module and the CasADi Function agree too; the document follows docs/export.schema.json; a file read back is of
kind `reference`."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import certroa
from certroa.active.posterior import GPPosterior
from certroa.active.readout import LCBReadout, certify_slice
from certroa.certificates.expression.region import ExpressionSublevel
from certroa.cli import main
from certroa.export import EXPORTERS, export_document, load_export, write_export
from certroa.export import evaluator as evaluator_module
from certroa.regions import Ball, Box, QuadraticSublevel, Union
from certroa.systems.generic import generic
from certroa.testing import assume_verified

DATA = Path(__file__).resolve().parents[1] / "data"
SCHEMA = Path(__file__).resolve().parents[2] / "docs" / "export.schema.json"
N_POINTS = 10_000


def expression_region():
    """A non-polynomial V in linear coordinates y = M^-1 x, cut to a box (every kind of instruction path)."""
    x = ca.vertcat(*[ca.SX.sym(f"x{i + 1}") for i in range(3)])
    V = x[0] ** 2 + 0.5 * x[0] * x[1] + ca.exp(0.3 * x[2]) - 1 - 0.3 * x[2] + ca.sin(x[1]) ** 2 / ca.sqrt(2.0 + x[2])
    M = np.array([[1.0, 0.2, 0.0], [0.0, 1.0, 0.1], [0.0, 0.0, 1.5]])
    return ExpressionSublevel(V, x, 0.4, [-0.7] * 3, [0.6, 0.7, 0.8], formula="(test)", coords=M,
                              evidence={"method": "test", "level": 0.4})


def readout_region():
    """A real LCB readout in 3-D: one slice plane (raster), the rest by the radial rule."""
    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, (80, 3))
    y = (np.linalg.norm(X, axis=1) < 0.8).astype(float)
    post = GPPosterior.from_data(X, y, outputscale=0.5, lengthscale=0.4, alpha=1e-3)
    core = QuadraticSublevel(np.eye(3), 0.04, name="core")
    raster = certify_slice(post, core, (0, 2), 1.0, 1.0, 0.5, base=16, depth=2)
    return LCBReadout(post, core, [(0, 2)], raster[None], 1.0, 1.0, 0.5, max_depth=6, name="readout")


def regions() -> dict:
    neural = certroa.load_region(DATA / "neural_case1.npz")
    P = np.array([[2.0, 0.3, 0.0], [0.3, 1.0, 0.1], [0.0, 0.1, 0.5]])
    return {
        "ball": Ball(0.6, 3, center=[0.1, -0.2, 0.0]),
        "box": Box([-0.5, -0.2, -0.9], [0.4, 0.7, 0.1]),
        "quadratic_sublevel": assume_verified(QuadraticSublevel(P, 0.3, evidence={"method": "test",
                                                                   "exclusion": {"c": 0.01}}),
                                              generic(lambda x: -x, 3, name="decay"), "f = -x: every level set"),
        "neural_sublevel": neural,
        "expression_sublevel": expression_region(),
        "union": Union([Ball(0.3, 3), Union([Box([0, 0, 0], [0.5, 0.5, 0.5]), QuadraticSublevel(P, 0.1)])]),
        "lcb_readout": readout_region(),
    }


def points(region, seed=0) -> np.ndarray:
    """10^4 states: uniform in a box around the region, a quarter of them on the coordinate planes."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.1, 1.1, (N_POINTS, region.n))
    if region.n > 2:
        X[: N_POINTS // 4, 1] = 0.0  # on the readout's (x1, x3) plane
    return X


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp("export")
    regs = regions()
    for name, r in regs.items():
        write_export(r, d / f"{name}.json")
        np.save(d / f"{name}_X.npy", points(r))
    return d, regs


STANDALONE = """
import sys
import numpy as np
sys.modules["certroa"] = None          # `import certroa` must fail here: the evaluator may not need it
sys.path.insert(0, sys.argv[1])
import certroa_evaluator as ev
assert "certroa" not in [m.split(".")[0] for m in sys.modules if sys.modules[m] is not None]
for name in sys.argv[2:]:
    doc = ev.load(f"{sys.argv[1]}/{name}.json")
    np.save(f"{sys.argv[1]}/{name}_flags.npy", ev.contains(doc, np.load(f"{sys.argv[1]}/{name}_X.npy")))
"""


def test_every_region_type_is_covered():
    assert set(regions()) == set(EXPORTERS) == set(evaluator_module.CONTAINS)


def test_exported_sets_evaluated_without_certroa_equal_contains(exported):
    d, regs = exported
    subprocess.run([sys.executable, "-c", STANDALONE, str(d), *regs], check=True, timeout=600)
    for name, r in regs.items():
        X = np.load(d / f"{name}_X.npy")
        mine, theirs = r.contains(X), np.load(d / f"{name}_flags.npy")
        assert 0 < mine.sum() < N_POINTS, name  # a test that can fail: the set is neither empty nor everything
        assert np.array_equal(mine, theirs), f"{name}: {np.sum(mine != theirs)} states differ"
    r, X = regs["lcb_readout"], np.load(d / "lcb_readout_X.npy")
    beyond = r.contains(X) & ~r.core.contains(X)
    assert beyond[X[:, 1] == 0].any() and beyond[X[:, 1] != 0].any()  # both rules (raster, radial) were used


def test_the_evaluator_imports_only_numpy_and_the_standard_library():
    tree = ast.parse(Path(evaluator_module.__file__).read_text())
    mods = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    mods |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert mods <= {"numpy", "json", "sys", "base64", "__future__"}


def test_sublevel_values_match(exported):
    d, regs = exported
    for name in ("quadratic_sublevel", "neural_sublevel", "expression_sublevel"):
        r, X = regs[name], np.load(d / f"{name}_X.npy")
        assert np.array_equal(evaluator_module.value(evaluator_module.load(d / f"{name}.json"), X), r.value(X))


def test_documents_follow_the_schema_and_state_the_claim(exported):
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads(SCHEMA.read_text())
    d, regs = exported
    for name in regs:
        doc = json.loads((d / f"{name}.json").read_text())
        jsonschema.validate(doc, schema)
    q = json.loads((d / "quadratic_sublevel.json").read_text())
    assert q["claim"]["level"] == 0.3 and q["claim"]["exclusion"] == {"c": 0.01}
    assert "the exclusion set E and its own proof" in q["claim"]["depends_on"]
    b = json.loads((d / "box.json").read_text())  # a hand-made set without a proof record: no claim
    assert b["kind"] == "reference" and b["claim"]["depends_on"] == []
    e = json.loads((d / "expression_sublevel.json").read_text())
    assert e["claim"]["domain"] == {"lo": [-0.7] * 3, "hi": [0.6, 0.7, 0.8]}


def test_system_fingerprint_and_proof_record_travel_with_the_region():
    system = certroa.load_case("case1")
    region = QuadraticSublevel(np.eye(2), 0.01)
    region.proof = {"schema": "certroa.proof/1", "kind": "verifier", "system": system.fingerprint}
    doc = export_document(region, system)
    assert doc["system"]["fingerprint"] == system.fingerprint and doc["system"]["state_units"] == ["rad", "rad/s"]
    assert doc["proof"]["system"] == system.fingerprint
    assert export_document(region)["system"]["fingerprint"] == system.fingerprint  # from the proof record


def test_read_back_is_a_reference_until_rechecked(exported):
    d, regs = exported
    for name, r in regs.items():
        back = load_export(d / f"{name}.json")
        assert back.kind == "reference" and back.status == "inconclusive"
        assert back.claimed["kind"] == r.kind
        X = np.load(d / f"{name}_X.npy")[:2000]
        assert np.array_equal(back.contains(X), r.contains(X))
        native = back.native()
        assert native.kind == "reference" and type(native) is type(r)
        assert np.array_equal(native.contains(X), r.contains(X))
    path = back.save(d / "back.npz")  # an imported region saves and loads like any other, still a reference
    assert certroa.load_region(path).kind == "reference"


def test_python_module_and_casadi_function(tmp_path):
    regs = regions()
    for name in ("quadratic_sublevel", "neural_sublevel", "expression_sublevel", "union", "ball", "box"):
        r, X = regs[name], points(regs[name], seed=1)[:3000]
        (py,) = write_export(r, tmp_path / f"m_{name}.py", "python")
        np.save(tmp_path / "X.npy", X)
        code = (f"import sys, numpy as np; sys.modules['certroa'] = None; sys.path.insert(0, {str(tmp_path)!r}); "
                f"import m_{name} as m; np.save({str(tmp_path / 'f.npy')!r}, m.region_contains(np.load("
                f"{str(tmp_path / 'X.npy')!r})))")
        subprocess.run([sys.executable, "-c", code], check=True, timeout=300)
        assert np.array_equal(np.load(tmp_path / "f.npy"), r.contains(X)), name
        files = write_export(r, tmp_path / f"{name}.casadi", "casadi")
        f = ca.Function.load(str(files[0]))
        g = np.array(f.map(X.shape[0])(X.T)[0]).ravel()
        assert np.array_equal(g <= 0, r.contains(X)), name
    with pytest.raises(certroa.CertroaError, match="json or --format python"):
        write_export(regs["lcb_readout"], tmp_path / "r.casadi", "casadi")


def test_cli_export_round_trip(tmp_path, capsys):
    region = QuadraticSublevel(np.diag([1.0, 2.0]), 0.2, name="q")
    src = region.save(tmp_path / "q.npz")
    assert main(["export", str(src), "--case", "case1"]) == 0
    assert "q.json" in capsys.readouterr().out
    doc = json.loads((tmp_path / "q.json").read_text())
    assert doc["system"]["name"] == "case1" and (tmp_path / "certroa_evaluator.py").exists()
    X = np.random.default_rng(0).uniform(-1, 1, (500, 2))
    np.savetxt(tmp_path / "X.csv", X, delimiter=",", header="x1,x2", comments="")
    out = subprocess.run([sys.executable, str(tmp_path / "certroa_evaluator.py"), str(tmp_path / "q.json"),
                          str(tmp_path / "X.csv")], check=True, capture_output=True, text=True, timeout=120).stdout
    assert np.array_equal(np.array(out.split(), int).astype(bool), region.contains(X))
    assert main(["export", str(src), "--format", "python", "--out", str(tmp_path / "q-1.py")]) == 2
