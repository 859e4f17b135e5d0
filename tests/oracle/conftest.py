import sys
from pathlib import Path

import pytest
import torch

import certroa
from certroa.certificates import sep_neighbourhood

torch.set_num_threads(1)
sys.path.insert(0, str(Path(__file__).parent))  # the reference labeller


@pytest.fixture(scope="session")
def systems():
    return {c: certroa.load_case(c) for c in ("case1", "case2", "case3")}


@pytest.fixture(scope="session")
def safe_regions(systems):
    return {c: sep_neighbourhood(s) for c, s in systems.items()}
