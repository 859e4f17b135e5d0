"""Points files are validated at the boundary (shape, names, finite values), each mistake named with its line."""

from __future__ import annotations

import numpy as np
import pytest

from certroa.errors import ConfigError
from certroa.evaluation import load_points


def test_valid_files(tmp_path):
    X = np.array([[0.1, -0.2], [0.3, 0.4]])
    np.save(tmp_path / "a.npy", X)
    np.savez(tmp_path / "b.npz", X=X, other=np.zeros(3))
    (tmp_path / "c.csv").write_text("x1,x2\n0.1,-0.2\n# a comment\n0.3, 0.4\n")
    (tmp_path / "d.txt").write_text("0.1 -0.2\n0.3 0.4  # inline comment\n")
    (tmp_path / "e.csv").write_text("theta,omega\n0.1,-0.2\n0.3,0.4\n")
    for name in ("a.npy", "b.npz", "c.csv", "d.txt"):
        assert np.array_equal(load_points(tmp_path / name, 2), X), name
    assert np.array_equal(load_points(tmp_path / "e.csv", 2, names=["theta", "omega"]), X)
    np.save(tmp_path / "one.npy", X[0])
    assert load_points(tmp_path / "one.npy", 2).shape == (1, 2)


@pytest.mark.parametrize(("text", "message"), [
    ("x1,x2\n0.1,0.2\n0.3,abc\n", "line 3: 'abc' is not a number"),
    ("0.1,0.2\n0.3\n", "line 2: 1 values, the first row has 2"),
    ("0.1,0.2\nnan,0.3\n", "row 2 holds nan"),
    ("0.1,inf\n", "row 1 holds inf"),
    ("x2,x1\n0.1,0.2\n", "header names"),
    ("", "no states"),
    ("0.1,0.2,0.3\n", "shape (1, 3)"),
])
def test_bad_text_files(tmp_path, text, message):
    path = tmp_path / "p.csv"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_points(path, 2)


def test_bad_numpy_files(tmp_path):
    np.savez(tmp_path / "noX.npz", states=np.zeros((2, 2)))
    with pytest.raises(ConfigError, match="has no array 'X'"):  # never another array in its place
        load_points(tmp_path / "noX.npz", 2)
    np.save(tmp_path / "obj.npy", np.array([None, {}], dtype=object), allow_pickle=True)
    with pytest.raises(ConfigError, match="Python objects"):
        load_points(tmp_path / "obj.npy", 2)
    np.save(tmp_path / "s.npy", np.array([["a", "b"]]))
    with pytest.raises(ConfigError, match="not numbers"):
        load_points(tmp_path / "s.npy", 2)
    np.save(tmp_path / "cube.npy", np.zeros((2, 2, 2)))
    with pytest.raises(ConfigError, match="shape"):
        load_points(tmp_path / "cube.npy", 2)
    with pytest.raises(ConfigError, match="does not exist"):
        load_points(tmp_path / "missing.npy", 2)
    (tmp_path / "p.json").write_text("[[0.1, 0.2]]")
    with pytest.raises(ConfigError, match="unknown file type"):
        load_points(tmp_path / "p.json", 2)
