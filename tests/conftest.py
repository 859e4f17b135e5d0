"""Shared fixtures: the paper cases, loaded once per session."""

from pathlib import Path

import numpy as np
import pytest
import torch

import certroa

torch.set_num_threads(1)
CASES = ("case1", "case2", "case3")
_NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


def pytest_collection_modifyitems(items):
    """The notebooks are slow checks: each runs the whole pipeline (smoke budgets, truth maps, figures) and asserts
    its key outputs.  The `slow` mark keeps them out of the default suite (`-m "not slow"`) and in the second half
    of the test command (`-m slow --nbmake tests notebooks`), which collects tests/ and so loads this hook."""
    for item in items:
        if Path(str(item.fspath)).resolve().is_relative_to(_NOTEBOOKS):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session", params=CASES)
def case(request):
    return certroa.load_case(request.param)


@pytest.fixture(scope="session")
def cases():
    return {name: certroa.load_case(name) for name in CASES}


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def flow_pendulum(tmp_path_factory):
    """A damped pendulum case file (window 1) with a flow budget small enough for unit tests (grid 4, depth 1,
    80 boxes); a case file, so region files record it."""
    case = tmp_path_factory.mktemp("case") / "pendulum.toml"
    case.write_text('[system]\nkind = "generic"\nequations = ["x2", "-sin(x1) - 0.5*x2"]\n\n[evaluation]\n'
                    'window = 1.0\n\n[flow]\ngrid = 4\nmax_depth = 1\nmax_boxes = 80\nt_max = 20.0\n')
    return certroa.load_case(case)
