"""The run directory: checked before any work starts, and cleared of an earlier run's outputs on request.

    check_run_dir(out, force=False, resume=False)   # ConfigError naming the fix, before any stage runs
    clear_outputs(out)                              # results.json, tables.md, regions/, figures/, truth/ files

A library call (`run_pipeline`) writes into any directory (notebooks re-run into the same one); the command
line refuses a non-empty `--out` unless `--force` (which clears the earlier run's outputs first, so no stale
region or figure is left beside the new results) or `--resume` (which continues the run recorded there).
"""

from __future__ import annotations

import os
from pathlib import Path

from certroa.errors import ConfigError

#: what `certroa run` writes into a run directory (docs/outputs.md): files, and folders with their file patterns
OUTPUT_FILES = ("results.json", "tables.md")
OUTPUT_DIRS = {"regions": "*.npz", "figures": "*.png", "truth": "*.npz"}


def check_run_dir(out: str | Path, *, force: bool = False, resume: bool = False) -> Path:
    """The run directory `out`, created and writable; ConfigError when it is a file, not writable, non-empty
    without `force` / `resume`, or without results.json to resume."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"--out {str(out)!r} is a file; give a directory for the run (e.g. runs/<case>)")
    if resume:
        if not (path / "results.json").is_file():
            raise ConfigError(f"--resume: {str(out)!r} holds no results.json to continue; drop --resume to start a run")
    elif path.is_dir() and any(path.iterdir()) and not force:
        raise ConfigError(f"--out {str(out)!r} is not empty; pass --force to replace the run there, --resume to "
                          "continue it, or give another directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out {str(out)!r}: cannot create the directory ({exc.strerror}); give a writable path") \
            from None
    if not os.access(path, os.W_OK):
        raise ConfigError(f"--out {str(out)!r} is not writable; give a writable directory")
    return path


def clear_outputs(out: str | Path) -> list[Path]:
    """Remove the outputs of an earlier run in `out` (only certroa's own files); returns what was removed."""
    path, removed = Path(out), []
    for name in OUTPUT_FILES:
        f = path / name
        if f.is_file():
            f.unlink()
            removed.append(f)
    for sub, pattern in OUTPUT_DIRS.items():
        d = path / sub
        if d.is_dir():
            for f in d.glob(pattern):
                if f.is_file():
                    f.unlink()
                    removed.append(f)
    return removed
