"""Fuzz: seeded malformed case files, points files and region files through the CLI's entry function.

Each of the 300 inputs is invalid by construction (a required key removed, a wrong type, a non-finite or
out-of-range number, an unknown key or kind, broken TOML, a formula outside the whitelist, a ragged or non-numeric
row, a NaN row, an .npz without X, a pickled array, bytes that are no region file...).  For each, `certroa.cli.main`
must return 2 with a short message on stderr that names the problem (the key, line or construct) and no traceback.
In-process, so the whole battery takes seconds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from certroa.cli import main
from certroa.regions import Ball

SEED = 20240614
N_CASES, N_POINTS, N_REGIONS = 160, 110, 36


# -- a small TOML writer for the documents below (numbers, strings, bools, lists, tables, arrays of tables) ---------
def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else ("-inf" if v == -math.inf else repr(v)))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _toml(doc: dict) -> str:
    lines, tables = [], []
    for k, v in doc.items():
        (tables if isinstance(v, dict) else lines).append((k, v))
    out = [f"{k} = {_value(v)}" for k, v in lines]
    for name, table in tables:
        plain = {k: v for k, v in table.items() if not (isinstance(v, list) and v and isinstance(v[0], dict))}
        arrays = {k: v for k, v in table.items() if k not in plain}
        out.append(f"[{name}]")
        out += [f"{k} = {_value(v)}" for k, v in plain.items()]
        for k, rows in arrays.items():
            for row in rows:
                out.append(f"[[{name}.{k}]]")
                out += [f"{kk} = {_value(vv)}" for kk, vv in row.items()]
    return "\n".join(out) + "\n"


def _bases():
    smib = {"name": "s", "system": {"kind": "smib", "M": 1.0, "D": 0.1, "Pm": 2.0, "Pmax": 2.5}}
    generic = {"name": "g", "system": {"kind": "generic", "equations": ["x2", "-sin(x1) - c*x2"], "params": {"c": 0.5}}}
    network = {"name": "n", "system": {"kind": "network",
                                       "unit": [{"H": 8.0, "D": 1.6, "E": 1.0566, "P": 0.7163},
                                                {"H": 6.0, "D": 1.2, "E": 1.0502, "P": 1.63}],
                                       "line": [{"from": 1, "to": 2, "R": 0.121, "X": 0.638}]}}
    return {"smib": smib, "generic": generic, "network": network}


BAD_FORMULAS = [("x1 +", "x1 +"), ("x1 ^ 2", "^"), ("y7 * x1", "y7"), ("__import__('os')", "__import__"),
                ("().__class__", "__class__"), ("(lambda: 1)()", "lambda"), ("x1 if x2 else 0", "if"),
                ("sinn(x1)", "sinn"), ("x1 ** 1000", "1000"), ("'text'", "text")]
STAGE_MISTAKES = [("expansion", "budget", "forty", "budget"), ("expansion", "budget", -3, "budget"),
                  ("oracle", "rho_max", "big", "rho_max"), ("oracle", "nonsense_key", 1, "nonsense_key"),
                  ("certificate", "max_cells", 0, "max_cells"), ("certificate", "rel_tol", [1, 2], "rel_tol"),
                  ("neural", "widths", "8,8", "widths"), ("neural", "R", -1.0, "R"),
                  ("evaluation", "window", -1.0, "window"), ("evaluation", "samples", 1.5, "samples"),
                  ("pipeline", "seed", "zero", "seed"), ("evaluation", "slices", ["x1,x9"], "x9")]


def _case_mutation(rng, k: int):
    """`(text, token)`: an invalid case file and a word its error message must contain."""
    kind = ["smib", "generic", "network"][k % 3]
    doc = _bases()[kind]
    doc["description"] = f"fuzz case {k}"  # every file distinct
    s = doc["system"]
    op = k // 3 % 10
    if op == 0:  # a required key removed
        if kind == "smib":
            key = str(rng.choice(["M", "D", "Pm", "Pmax"]))
            del s[key]
        elif kind == "generic":
            key = "equations"
            del s[key]
        else:
            where, key = (s["unit"][int(rng.integers(2))], str(rng.choice(["H", "D", "E", "P"]))) \
                if rng.random() < 0.6 else (s["line"][0], str(rng.choice(["from", "to", "X"])))
            del where[key]
        return _toml(doc), key
    if op == 1:  # a number of the wrong type
        bad = [rng.choice(["abc", "1.0"]), True, [1.0, 2.0], {"a": 1}][int(rng.integers(4))]
        if kind == "smib":
            key = str(rng.choice(["M", "D", "Pm", "Pmax"]))
            s[key] = bad
        elif kind == "generic":
            key = "c"
            s["params"]["c"] = bad
        else:
            key = str(rng.choice(["H", "D", "E", "P"]))
            s["unit"][int(rng.integers(2))][key] = bad
        return _toml(doc), key
    if op == 2:  # non-finite or out of range
        bad = [math.nan, math.inf, -math.inf, -1.0, 0.0][int(rng.integers(5))]
        if kind == "smib":
            key = str(rng.choice(["M", "Pmax"]))
            s[key] = bad
        elif kind == "generic":
            key = "c"
            s["params"]["c"] = bad if not (bad == 0.0 or bad == -1.0) else math.nan
        else:
            key = str(rng.choice(["H", "X"]))
            if key == "X":  # a negative or zero reactance can be physical: only non-finite ones
                bad = [math.nan, math.inf, -math.inf][int(rng.integers(3))]
            (s["unit"][0] if key == "H" else s["line"][0])[key] = bad
        return _toml(doc), key
    if op == 3:  # an unknown key
        where = [doc, s, s.get("unit", [s])[0] if kind == "network" else s][int(rng.integers(3))]
        key = f"unexpected_{int(rng.integers(1000))}"
        where[key] = 1.0
        return _toml(doc), key
    if op == 4:  # an unknown system kind
        s["kind"] = str(rng.choice(["smib2", "grid", "Network", ""]))
        return _toml(doc), "kind"
    if op == 5:  # broken TOML
        text = _toml(doc)
        cut = [text.replace("=", "", 1), text.replace("]", "", 1), text.replace('"', "", 1), text + "x = [1, 2\n"]
        return cut[int(rng.integers(4))], "TOML"
    if op == 6:  # a formula outside the whitelist
        formula, token = BAD_FORMULAS[int(rng.integers(len(BAD_FORMULAS)))]
        eq = _bases()["generic"]
        eq["description"] = doc["description"]
        eq["system"]["equations"] = [formula, "-x2"]
        return _toml(eq), token
    if op == 7:  # a mistake in a stage table
        table, key, value, token = STAGE_MISTAKES[int(rng.integers(len(STAGE_MISTAKES)))]
        doc.setdefault(table, {})[key] = value
        return _toml(doc), token
    if op == 8:  # structure: lines naming units that do not exist, equations of the wrong type
        if kind == "network":
            s["line"][0]["to"] = int(rng.choice([3, 9, 0, -1]))
            return _toml(doc), "unit"
        if kind == "generic":
            s["equations"] = [[1, 2], 3.0, [], "x2"][int(rng.integers(4))]
            return _toml(doc), "equations"
        s["Pm"] = 3.0  # |Pm| >= Pmax: no equilibrium
        return _toml(doc), "Pmax"
    text = _toml(doc)  # op 9: a table where a value belongs, or a value where a table belongs
    return text.replace('kind = "', 'kind = ["', 1).replace(f'"{kind}"', f'"{kind}"]', 1), "kind"


CASES = [_case_mutation(np.random.default_rng(SEED + k), k) for k in range(N_CASES)]


def _short_error(err: str, token: str) -> None:
    assert "Traceback" not in err, err
    assert token.lower() in err.lower(), (token, err)
    lines = [line for line in err.splitlines() if line.strip()]
    assert 1 <= len(lines) <= 6 and max(map(len, lines)) < 500, err


@pytest.mark.parametrize("k", range(N_CASES))
def test_malformed_case_files(k, tmp_path, capsys):
    text, token = CASES[k]
    path = tmp_path / "case.toml"
    path.write_text(text)
    command = [["validate", str(path)], ["info", str(path)],
               ["run", str(path), "--out", str(tmp_path / "run"), "--methods", "lqr", "--quiet"]][k % 3]
    assert main(command) == 2, text
    _short_error(capsys.readouterr().err, token)
    assert not (tmp_path / "run").exists()


def _points_mutation(rng, k: int, d):
    """`(path, token)`: an invalid points file for a region in R^2."""
    m = int(rng.integers(2, 8))
    X = rng.uniform(-1, 1, (m, 2))
    row = int(rng.integers(m))
    op = k % 11
    if op == 0:  # a non-numeric field
        lines = [f"{a:.6f},{b:.6f}" for a, b in X]
        lines[row] = lines[row].split(",")[0] + "," + str(rng.choice(["abc", "1.2.3", "--", "0x1g"]))
        (d / "p.csv").write_text("\n".join(lines) + "\n")
        return d / "p.csv", f"line {row + 1}"
    if op == 1:  # a ragged row
        lines = [f"{a:.6f} {b:.6f}" for a, b in X]
        lines[row] += " 0.5" if rng.random() < 0.5 else ""
        if lines[row].count(" ") == 1:
            lines[row] = lines[row].split(" ")[0]
        (d / "p.txt").write_text("\n".join(lines) + "\n")
        return d / "p.txt", "line" if row else "values"
    if op == 2:  # NaN or inf in a text row
        lines = [f"{a:.6f},{b:.6f}" for a, b in X]
        lines[row] = f"{str(rng.choice(['nan', 'inf', '-inf', '1e999']))},0.1"
        (d / "p.csv").write_text("x1,x2\n" + "\n".join(lines) + "\n")
        return d / "p.csv", f"row {row + 1}"
    if op == 3:  # NaN / inf in an array
        X[row, int(rng.integers(2))] = [np.nan, np.inf, -np.inf][int(rng.integers(3))]
        np.save(d / "p.npy", X)
        return d / "p.npy", f"row {row + 1}"
    if op == 4:  # an .npz without X
        np.savez(d / "p.npz", **{str(rng.choice(["x", "states", "arr_0"])): X})
        return d / "p.npz", "'X'"
    if op == 5:  # the wrong number of columns
        np.save(d / "p.npy", rng.uniform(-1, 1, (m, int(rng.choice([1, 3, 4])))))
        return d / "p.npy", "shape"
    if op == 6:  # an array of Python objects (never unpickled)
        np.save(d / "p.npy", np.array([{"x": 1}, None], dtype=object), allow_pickle=True)
        return d / "p.npy", "Python objects"
    if op == 7:  # a header that is not the state names
        lines = [f"{a:.6f},{b:.6f}" for a, b in X]
        (d / "p.csv").write_text(str(rng.choice(["a,b", "x2,x1", "x1,x2,x3", "theta,omega"])) + "\n" + "\n".join(lines))
        return d / "p.csv", "header"
    if op == 8:  # bytes that are no text / no numpy file
        (d / "p.csv").write_bytes(bytes(rng.integers(128, 256, 64).astype(np.uint8)))
        return d / "p.csv", "text"
    if op == 9:  # an empty file, or comments only
        (d / "p.txt").write_text(str(rng.choice(["", "# nothing\n", "x1,x2\n"])))
        return d / "p.txt", "no states"
    (d / "p.json").write_text("[[0.1, 0.2]]")  # an unknown file type
    return d / "p.json", "file type"


@pytest.fixture(scope="module")
def ball(tmp_path_factory):
    return Ball(0.5, 2).save(tmp_path_factory.mktemp("region") / "ball.npz")


@pytest.mark.parametrize("k", range(N_POINTS))
def test_malformed_points_files(k, ball, tmp_path, capsys):
    path, token = _points_mutation(np.random.default_rng(SEED + 1000 + k), k, tmp_path)
    assert main(["check", str(ball), "--points", str(path), "--no-oracle"]) == 2
    _short_error(capsys.readouterr().err, token)


@pytest.mark.parametrize("k", range(N_REGIONS))
def test_files_that_are_not_regions(k, tmp_path, capsys):
    rng = np.random.default_rng(SEED + 2000 + k)
    path = tmp_path / "r.npz"
    op = k % 6
    if op == 0:
        path.write_bytes(bytes(rng.integers(0, 256, 200).astype(np.uint8)))
    elif op == 5:
        np.savez(path, __meta__=np.array([{"type": "ball"}], dtype=object), allow_pickle=True)  # never unpickled
    elif op == 1:
        np.savez(path, X=rng.uniform(size=(3, 2)))  # an archive, but no region description
    elif op == 2:
        np.save(tmp_path / "r.npy", rng.uniform(size=(3, 2)))
        path = tmp_path / "r.npy"
    elif op == 3:
        np.savez(path, __meta__=np.array("{not json"))
    else:
        np.savez(path, __meta__=np.array('{"type": "ball", "n": 2}'))
    pts = tmp_path / "p.npy"
    np.save(pts, np.zeros((1, 2)))
    assert main(["check", str(path), "--points", str(pts), "--no-oracle"]) == 2
    _short_error(capsys.readouterr().err, "region")


def test_the_battery_is_large_enough():
    assert N_CASES + N_POINTS + N_REGIONS >= 200 and len({t for t, _ in CASES}) == N_CASES
