"""The side-by-side table of `baselines/run_all.py`: paper values in parentheses, missing methods shown as such."""

import sys
from pathlib import Path

# baselines/ is a folder of scripts at the repository root, not part of the installed package
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from baselines.run_all import format_case  # noqa: E402


def test_side_by_side_table():
    rows = {"lqr": {"slices": {"x1,x2": 2.5}, "mean_pct": 2.5, "status": "verified", "seconds": 1.0, "queries": None},
            "quadratic": "ImportError: not built",
            "neural": {"slices": {"x1,x2": 15.0}, "mean_pct": 15.0, "status": "verified", "seconds": 9.0,
                       "queries": None},
            "proposed": {"slices": {"x1,x2": 50.0}, "mean_pct": 50.0, "status": "estimated", "seconds": 30.0,
                         "queries": 48},
            "grid_simulation": {"slices": {"x1,x2": 75.0}, "mean_pct": 75.0, "status": "reference", "seconds": 2.0,
                                "queries": 1600},
            "truth": {"x1,x2": 75.4}}
    text = format_case("case1", rows)
    assert "| x1,x2 | 2.50 (2.23) | n/a | 15.00 (13.80) | 50.00 (44.63) | 75.00 | 75.40 |" in text
    assert "quadratic: ImportError" in text and "48 oracle simulations" in text
