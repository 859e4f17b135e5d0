"""Repository-wide pytest hook: the notebooks are slow checks.

Each notebook runs the whole pipeline (smoke budgets, truth maps, figures) and asserts its key outputs; together
they take minutes.  They carry the `slow` mark, so the default suite (`-m "not slow"`, README) stays short and the
second half of the CI command (`-m slow --nbmake tests notebooks`) runs them.
"""

from pathlib import Path

import pytest

_NOTEBOOKS = Path(__file__).resolve().parent / "notebooks"


def pytest_collection_modifyitems(items):
    for item in items:
        if Path(str(item.fspath)).resolve().is_relative_to(_NOTEBOOKS):
            item.add_marker(pytest.mark.slow)
