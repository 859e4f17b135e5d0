"""`load_points(path, n, names=None)`: a file of states, validated at the boundary (ConfigError naming the fix).

Accepted files (one state per row, SEP-shifted coordinates):

* `.npy`: a numeric `(m, n)` array (or one `(n,)` state); object arrays are refused (never unpickled);
* `.npz`: the array `X` (no other array is guessed);
* `.csv` / `.txt`: comma- or blank-separated numbers, one row per state; an optional first row of names, which
  must be the state names (`x1..xn`, or the case's `state_names`) in order; `#` starts a comment.

Every row must have n finite numbers: ragged rows, non-numeric fields, NaN and inf are refused with the line
(or row) that shows it.  Why by hand for text: `numpy.loadtxt` reports a ragged or non-numeric row as a bare
ValueError without saying which; the check is a loop over lines.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from certroa.errors import ConfigError

SUFFIXES = (".npy", ".npz", ".csv", ".txt")
_HINT = "one state per row: .npy / .npz (array X) / .csv or .txt with n numbers per row"


def _fail(path, msg: str):
    raise ConfigError(f"points file {str(path)!r}: {msg}")


def _parse_text(path: Path) -> tuple[np.ndarray, list[str] | None]:
    """`(rows (m, k), header names or None)`; ConfigError naming the first bad line."""
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        _fail(path, f"not a text file; {_HINT}")
    rows, header, header_line = [], None, 0
    for k, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        fields = [f.strip() for f in (line.split(",") if "," in line else line.split())]
        values = []
        for f in fields:
            try:
                values.append(float(f))
            except ValueError:
                values.append(None)
        if any(v is None for v in values):
            if rows or header is not None:
                bad = fields[[v is None for v in values].index(True)]
                _fail(path, f"line {k}: {bad[:30]!r} is not a number")
            if not all(re.fullmatch(r"[A-Za-z_][\w.]*", f) for f in fields):
                _fail(path, f"line {k}: a header row holds only state names, got {line[:60]!r}")
            header, header_line = fields, k
            continue
        if rows and len(values) != len(rows[0]):
            _fail(path, f"line {k}: {len(values)} values, the first row has {len(rows[0])} (ragged rows)")
        rows.append(values)
    if not rows:
        _fail(path, f"no states in the file; {_HINT}")
    if header is not None and len(header) != len(rows[0]):
        _fail(path, f"line {header_line}: the header has {len(header)} names, the rows {len(rows[0])} values")
    return np.array(rows, dtype=np.float64), header


def load_points(path: str | Path, n: int | None = None, names: list[str] | None = None) -> np.ndarray:
    """Read and validate states (module docstring); returns an `(m, n)` float64 array, m >= 1.

    Args:
        path: the file.
        n: the state dimension the rows must have (None: any, the same for every row).
        names: the state names a text header may give besides `x1..xn` (e.g. the case's `state_names`).
    """
    path = Path(path)
    if not path.is_file():
        _fail(path, "does not exist" if not path.exists() else "is a directory, not a file")
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        _fail(path, f"unknown file type {path.suffix!r}; {_HINT}")
    if suffix in (".npy", ".npz"):
        try:
            loaded = np.load(path, allow_pickle=False)
        except (ValueError, OSError, EOFError) as exc:
            why = "it holds Python objects" if "Object arrays" in str(exc) else "not a numpy file"
            _fail(path, f"cannot be read ({why}); {_HINT}")
        if suffix == ".npz":
            if not hasattr(loaded, "files"):
                _fail(path, "is a .npy array, not an .npz archive; rename it to .npy")
            with loaded as z:
                if "X" not in z.files:
                    _fail(path, f"has no array 'X' (arrays: {z.files[:8]}); save the states with np.savez(path, X=X)")
                try:
                    X = z["X"]
                except ValueError:
                    _fail(path, "its array 'X' holds Python objects; save a numeric array")
        else:
            if hasattr(loaded, "files"):
                loaded.close()
                _fail(path, "is an .npz archive, not a .npy array; rename it to .npz (with the states as X)")
            X = loaded
        header = None
    else:
        X, header = _parse_text(path)
    X = np.asarray(X)
    if X.dtype.kind not in "biuf":
        _fail(path, f"holds {X.dtype} values, not numbers")
    X = X.astype(np.float64)
    if X.ndim == 1:
        X = X[None, :]
    if X.ndim != 2 or X.shape[0] == 0 or (n is not None and X.shape[1] != n):
        _fail(path, f"expected an (m, {n if n is not None else 'n'}) array of states with m >= 1, got shape {X.shape}")
    default = [f"x{i + 1}" for i in range(X.shape[1])]
    if header is not None and header not in (default, list(names or default)):
        _fail(path, f"the header names {header} are not the states {list(names or default)} (or {default})")
    bad = np.flatnonzero(~np.all(np.isfinite(X), axis=1))
    if bad.size:
        v = X[bad[0]][~np.isfinite(X[bad[0]])][0]
        _fail(path, f"row {int(bad[0]) + 1} holds {'nan' if math.isnan(v) else v} ({bad.size} row(s) with NaN or "
                    "inf); give finite states")
    return X
